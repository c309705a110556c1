"""Validate before work, say what is really wrong: each odd input gives one line naming the
thing and what to do, exit 1 (2 for usage), no traceback, and leaves the output directory as
it was. The cases are those of the field report (FIFO, device, symlink loop, long names, a
parent that is a file, roles sharing a topic, wrong types, empty joint names, corrupt storage,
absurd numbers, missing .msg files, window lengths)."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from tests.cli.conftest import Run, listing


def _one_line(rc: int, lines: list[str], code: int, *needles: str) -> None:
    assert rc == code, lines
    assert len(lines) == 1, lines
    assert lines[0].startswith("swaylab: error: "), lines
    for needle in needles:
        assert needle in lines[0], lines


@pytest.mark.parametrize(("window", "code"), [("1e-9", 2), ("0", 2), ("-3", 2), ("inf", 2),
                                              ("nan", 2), ("1e300", 2)])
def test_window_length_is_checked_first(tmp_path: Path, run: Run, log: Path, window: str,
                                        code: int) -> None:
    t0 = time.monotonic()
    rc, lines = run("ingest", log, "-o", tmp_path / "o.parquet", "--window-s", window)
    _one_line(rc, lines, code, "--window-s", "seconds")
    assert time.monotonic() - t0 < 5.0  # was a hang (> 10 min) for 1e-9
    assert listing(tmp_path) == ["walk.mcap"]


def test_library_window_check_is_typed(tmp_path: Path, log: Path) -> None:
    from pipeline.ingest.errors import WindowError
    from pipeline.ingest.stream import stream_to_file

    for window in (1e-9, float("inf"), float("nan")):
        with pytest.raises(WindowError):
            stream_to_file(log, tmp_path / "o.parquet", window_s=window)
    assert listing(tmp_path) == ["walk.mcap"]


def test_inputs_that_are_not_logs(tmp_path: Path, run: Run) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    _one_line(*run("ingest", fifo, "-o", tmp_path / "o.npz"), 1, "named pipe (FIFO)")
    _one_line(*run("inspect", "/dev/zero"), 1, "/dev/zero: a character device")
    a, b = tmp_path / "a", tmp_path / "b"
    a.symlink_to(b)
    b.symlink_to(a)
    _one_line(*run("ingest", a, "-o", tmp_path / "o.npz"), 1, "loop of symbolic links")
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "gone.mcap")
    _one_line(*run("inspect", dangling), 1, "symbolic link to", "gone.mcap")
    assert listing(tmp_path) == ["a", "b", "dangling", "pipe"]


def test_corrupt_db3_is_named(tmp_path: Path, run: Run, cli_streams: object) -> None:
    from pipeline.logio import write_log

    bag = write_log(cli_streams, tmp_path / "bag", "ros2")  # type: ignore[arg-type]
    db3 = next(bag.glob("*.db3"))
    db3.write_bytes(os.urandom(4096))
    _one_line(*run("ingest", bag, "-o", tmp_path / "o.npz"), 1, db3.name,
              "neither SQLite databases nor MCAP files")


def test_output_paths(tmp_path: Path, run: Run, log: Path) -> None:
    _one_line(*run("ingest", log, "-o", tmp_path / ("x" * 300 + ".npz")), 1,
              "file name is too long")
    afile = tmp_path / "afile"
    afile.write_text("")
    _one_line(*run("ingest", log, "-o", afile / "o.npz"), 1, "afile is a file, not a directory")
    _one_line(*run("ingest", log, "-o", tmp_path / "no" / "such" / "o.npz"), 1,
              "does not exist")
    _one_line(*run("ingest", log, "-o", tmp_path / "o.xlsx"), 2, "extension")
    assert listing(tmp_path) == ["afile", "walk.mcap"]


def test_topic_roles(tmp_path: Path, run: Run, log: Path) -> None:
    out = tmp_path / "o.npz"
    _one_line(*run("ingest", log, "-o", out, "--imu", "/joint_states"), 2,
              "/joint_states is given to both joint_states and imu")
    _one_line(*run("inspect", log, "--tire-compression", "/calibration/corner_heights"), 2,
              "given to both corner_heights and tire_compression")
    _one_line(*run("ingest", log, "-o", out, "--imu", "", "--joint-states", "/imu/data"), 1,
              "/imu/data cannot be the joint_states topic", "sensor_msgs/msg/Imu")
    _one_line(*run("ingest", log, "-o", out, "--imu", "", "--corner-heights", "/imu/data"), 1,
              "/imu/data cannot be the corner_heights topic", "reads sensor_msgs/msg/Range")
    assert listing(tmp_path) == ["walk.mcap"]


def test_inspect_reports_a_wrong_type_role(run: Run, log: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    from pipeline.cli.main import main

    assert main(["inspect", str(log), "--imu", "", "--corner-heights", "/imu/data"]) == 0
    out = capsys.readouterr().out
    assert "WRONG TYPE" in out and "problem: topic /imu/data cannot be" in out


@pytest.mark.parametrize("names", [",,,", "", " , ", "a,,b", "a,b,a"])
def test_joint_names_must_be_names(tmp_path: Path, run: Run, log: Path, names: str) -> None:
    _one_line(*run("ingest", log, "-o", tmp_path / "o.npz", "--joint-names", names), 2,
              "--joint-names")


def test_msg_files_must_exist(tmp_path: Path, run: Run, log: Path) -> None:
    _one_line(*run("inspect", log, "--msg", f"a/msg/B={tmp_path / 'missing.msg'}"), 2,
              "missing.msg does not exist")
    _one_line(*run("ingest", log, "-o", tmp_path / "o.npz", "--msg", f"a/msg/B={tmp_path}"), 2,
              "is not a regular file")


@pytest.mark.parametrize("argv", [
    ["--lift", "6:1e308"], ["--lift", "6:-0.1"], ["--lift", "6:nan"], ["--lift", "9:0.1"],
    ["--lift", "6"], ["--payload", "nan"], ["--payload", "-5"], ["--k", "0"], ["--k", "inf"],
    ["--offset", "0", "0", "nan"], ["--offset", "1e308", "0", "0"]])
def test_pose_numbers(run: Run, argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    rc, lines = run("pose", *argv)
    _one_line(rc, lines, 2, argv[0])
    assert capsys.readouterr().out == ""


@pytest.mark.parametrize("argv", [["--payload", "nan"], ["--steps", "99"],
                                  ["--spring-spread", "inf"], ["--imu-offset-s", "nan"]])
def test_simulate_numbers(tmp_path: Path, run: Run, argv: list[str]) -> None:
    _one_line(*run("simulate", *argv, "-o", tmp_path / "w.mcap"), 2, argv[0])
    assert listing(tmp_path) == []


@pytest.mark.parametrize("argv", [["nosuch"], ["ingest"], ["ingest", "x.mcap"],
                                  ["inspect", "x", "--bogus"], ["pose", "--lift"],
                                  ["simulate", "-o"]])
def test_usage_errors_exit_2(run: Run, argv: list[str]) -> None:
    _one_line(*run(*argv), 2, "--help")
