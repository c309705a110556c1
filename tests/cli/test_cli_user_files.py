"""Issue 18's cases of lost user files, tried as a user would: each refused with one line before
any work, the user's file byte for byte unchanged; a real earlier output is still replaced."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from pipeline.fileio.markers import MARKER_NAME
from pipeline.fileio.outputs import OutputDir
from tests.cli.conftest import Run

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
RIG = "".join(f"corner_{k} = [{1.375 * np.cos(np.radians(30 + 60 * (k - 1))):.4f}, "
              f"{1.375 * np.sin(np.radians(30 + 60 * (k - 1))):.4f}, -0.30]\n"
              for k in range(1, 7))


def _tree(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def _refused(rc: int, lines: list[str], *needles: str) -> None:
    assert rc == 1 and len(lines) == 1 and lines[0].startswith("swaylab: error: "), lines
    for needle in needles:
        assert needle in lines[0], lines


def test_export_never_replaces_a_field_log(tmp_path: Path, run: Run, log: Path) -> None:
    field = tmp_path / "my_field_log.mcap"
    shutil.copy(SAMPLES / "walk_sway.mcap", field)  # a valid MCAP, recorded elsewhere
    before = field.read_bytes()
    rc, lines = run("export", log, "-o", field, "--overwrite")
    _refused(rc, lines, "my_field_log.mcap", "not an earlier swaylab export output")
    assert field.read_bytes() == before
    out = tmp_path / "est.mcap"
    assert run("export", log, "-o", out)[0] == 0
    first = out.stat().st_mtime_ns
    assert run("export", log, "-o", out, "--overwrite")[0] == 0  # its own output: replaced
    assert out.stat().st_mtime_ns >= first and list(tmp_path.glob(".*")) == []


@pytest.mark.parametrize("name", ["my_data.parquet", "my_arrays.npz"])
def test_ingest_never_replaces_the_users_table(tmp_path: Path, run: Run, log: Path,
                                               name: str) -> None:
    import pandas as pd

    mine = tmp_path / name
    if name.endswith(".parquet"):
        pd.DataFrame({"a": [1.0, 2.0]}).to_parquet(mine)
    else:
        np.savez(mine, a=np.arange(3))
    before = mine.read_bytes()
    rc, lines = run("ingest", log, "-o", mine, "--overwrite")
    _refused(rc, lines, name, "not an earlier swaylab telemetry output")
    assert mine.read_bytes() == before
    ours = tmp_path / f"ours{mine.suffix}"
    assert run("ingest", log, "-o", ours)[0] == 0
    assert run("ingest", log, "-o", ours, "--overwrite")[0] == 0


def test_calibrate_never_replaces_its_rig_or_a_text_file(tmp_path: Path, run: Run) -> None:
    cal = tmp_path / "cal.mcap"
    shutil.copy(SAMPLES / "calibration.mcap", cal)
    rig = tmp_path / "rig.toml"
    rig.write_text("[corners]\n" + RIG)
    settings = tmp_path / "settings.toml"
    settings.write_text("threads = 4\n")
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes\n")
    before = _tree(tmp_path)
    rc, lines = run("calibrate", cal, "--rig", rig, "-o", rig, "--overwrite")
    _refused(rc, lines, "rig.toml", "is an input")
    for target in (settings, notes):
        rc, lines = run("calibrate", cal, "-o", target, "--overwrite")
        _refused(rc, lines, target.name, "not an earlier swaylab springs output")
    assert _tree(tmp_path) == before
    springs = tmp_path / "springs.toml"
    assert run("calibrate", cal, "--rig", rig, "-o", springs)[0] == 0
    assert springs.read_text().startswith("# swaylab-output: springs ")
    assert run("calibrate", cal, "--rig", rig, "-o", springs, "--overwrite")[0] == 0


def _add_user_files(d: Path) -> dict[str, bytes]:
    (d / "NOTES.md").write_text("my notes")
    (d / "mysub").mkdir()
    (d / "mysub" / "keep.txt").write_text("keep")
    return _tree(d)


def test_estimate_overwrite_keeps_files_the_user_added(tmp_path: Path, run: Run,
                                                       log: Path) -> None:
    out = tmp_path / "est"
    assert run("estimate", log, "-o", out)[0] == 0
    assert run("estimate", log, "-o", out, "--overwrite")[0] == 0  # an earlier output
    before = _add_user_files(out)
    rc, lines = run("estimate", log, "-o", out, "--overwrite")
    _refused(rc, lines, "est holds files swaylab estimate did not write", "NOTES.md, mysub/")
    assert _tree(out) == before


def _earlier(d: Path, command: str) -> None:
    with OutputDir(d, command=command) as od:
        od.file("report.html").write_text("<html></html>")


@pytest.mark.parametrize("command", ["run", "predict"])
def test_run_and_predict_overwrite_keep_files_the_user_added(tmp_path: Path, run: Run,
                                                             log: Path, command: str) -> None:
    out = tmp_path / "out"
    _earlier(out, command)
    before = _add_user_files(out)
    argv = (["--springs", str(SAMPLES / "calibration.truth.json"), "--reference", str(log)]
            if command == "run" else [])
    rc, lines = run(command, *argv, "-o", out, "--overwrite")
    _refused(rc, lines, f"swaylab {command} did not write", "NOTES.md, mysub/")
    assert _tree(out) == before


def test_batch_keeps_an_annotation_beside_a_log(tmp_path: Path, run: Run, log: Path) -> None:
    out = tmp_path / "b"
    (out / "logs").mkdir(parents=True)
    (out / MARKER_NAME).write_text(json.dumps({
        "command": "batch", "settings": {}, "files": ["results.csv", "results.parquet",
                                                      "index.html"], "dirs": ["logs"]}))
    with OutputDir(out / "logs" / "walk.mcap", command="batch-log") as od:
        od.file("row.json").write_text("{}")
    (out / "logs" / "walk.mcap" / "annotation.txt").write_text("slipped at step 3")
    before = _tree(out)
    for argv in ([], ["--overwrite"]):
        rc, lines = run("batch", log, "-o", out, *argv)
        _refused(rc, lines, "logs/walk.mcap/annotation.txt")
        assert _tree(out) == before
