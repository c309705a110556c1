"""Output markers: a file is an earlier output only when it carries swaylab's marker (written
and read back through the real formats: MCAP, Parquet, NPZ, TOML, JSON), a directory only when
its marker lists everything in it; inputs that are FIFOs are refused at once."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import Writer

from pipeline.errors import OutputError
from pipeline.export.write import EXPORT, write_mcap
from pipeline.fileio.errors import InputFileError
from pipeline.fileio.inputs import check_input_path
from pipeline.fileio.markers import (
    MARKER_NAME,
    file_marker,
    json_marker,
    marker_line,
    npz_marker,
)
from pipeline.fileio.outputs import OutputDir, check_output_file


def _foreign_mcap(path: Path) -> Path:
    """A valid MCAP with a summary and a metadata record of its own, not swaylab's."""
    with path.open("wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="field-recorder")
        w.add_metadata("recording", {"site": "mars yard"})
        w.finish()
    return path


def test_mcap_marker_is_the_export_record(tmp_path: Path) -> None:
    ours = write_mcap(tmp_path / "ours.mcap", [])
    field = _foreign_mcap(tmp_path / "field.mcap")
    assert file_marker(ours, "mcap") == EXPORT
    assert file_marker(field, "mcap") is None
    before = field.read_bytes()
    with pytest.raises(OutputError, match="not an earlier swaylab export output"):
        check_output_file(field, what=EXPORT, overwrite=True)
    assert field.read_bytes() == before
    assert check_output_file(ours, what=EXPORT, overwrite=True) == ours


def test_npz_toml_and_json_markers(tmp_path: Path) -> None:
    mine = tmp_path / "mine.npz"
    np.savez(mine, a=np.arange(3))
    ours = tmp_path / "ours.npz"
    np.savez(ours, a=np.arange(3), **npz_marker("telemetry"))
    assert (file_marker(mine, "npz"), file_marker(ours, "npz")) == (None, "telemetry")
    with np.load(ours, allow_pickle=False) as z:  # no pickle needed to read it back
        assert str(z["swaylab_output"]) == "telemetry"

    toml = tmp_path / "springs.toml"
    toml.write_text(marker_line("springs") + 'model = "linear"\n')
    settings = tmp_path / "settings.toml"
    settings.write_text("# my settings\nthreads = 4\n")
    assert file_marker(toml, "toml") == "springs" and file_marker(settings, "toml") is None
    import tomllib

    assert tomllib.loads(toml.read_text()) == {"model": "linear"}  # readers skip the marker

    js = tmp_path / "a.json"
    js.write_text(json.dumps({"x": 1, **json_marker("telemetry")}))
    plain = tmp_path / "b.json"
    plain.write_text(json.dumps({"swaylab_output": 3}))
    assert file_marker(js, "json") == "telemetry" and file_marker(plain, "json") is None
    assert file_marker(tmp_path / "fig.png", "png") is None  # formats without a marker


def test_directory_with_user_files_is_refused_naming_them(tmp_path: Path) -> None:
    out = tmp_path / "est"
    with OutputDir(out, command="estimate") as od:
        od.file("moves.csv").write_text("a\n")
        od.file("figures/x.svg").write_text("<svg/>")
    marker = json.loads((out / MARKER_NAME).read_text())
    assert marker["files"] == ["figures/x.svg", "moves.csv"] and marker["dirs"] == ["figures"]
    with OutputDir(out, command="estimate", overwrite=True) as od:  # an earlier output: replaced
        od.file("moves.csv").write_text("b\n")
    assert (out / "moves.csv").read_text() == "b\n" and not (out / "figures").exists()

    (out / "NOTES.md").write_text("my notes")
    (out / "mysub").mkdir()
    (out / "mysub" / "keep.txt").write_text("keep")
    for overwrite in (False, True):
        with pytest.raises(OutputError) as err, \
                OutputDir(out, command="estimate", overwrite=overwrite):
            pass
        assert "NOTES.md, mysub/" in str(err.value) and "\n" not in str(err.value)
    assert (out / "NOTES.md").read_text() == "my notes"
    assert (out / "mysub" / "keep.txt").read_text() == "keep"


def test_a_fifo_input_is_refused_at_once(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo.mcap"
    os.mkfifo(fifo)
    t0 = time.perf_counter()
    with pytest.raises(InputFileError, match=r"--springs .*fifo\.mcap: a named pipe"):
        check_input_path(fifo, "--springs")
    with pytest.raises(InputFileError, match="a character device"):
        check_input_path("/dev/zero", "log")
    assert time.perf_counter() - t0 < 1.0
    check_input_path(tmp_path / "missing.toml")  # left to the reader, which says what to do
    check_input_path(tmp_path)  # a directory (a ROS 2 bag) is fine
