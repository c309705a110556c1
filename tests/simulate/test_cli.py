"""``swaylab simulate`` refusals: one stderr line, a non-zero exit, nothing left behind."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import pytest

from pipeline.cli.main import main
from pipeline.simulate.output import write_simulation
from pipeline.simulate.run import Simulation


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, list[str]]:
    rc = main(["simulate", *argv])
    err = capsys.readouterr().err
    return rc, err.strip().splitlines()


def _listing(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir())


def test_existing_output_is_refused_without_overwrite(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "walk.mcap"
    out.write_bytes(b"precious")
    rc, lines = _run(capsys, "-o", str(out))
    assert rc == 1 and len(lines) == 1
    assert "exists" in lines[0] and "--overwrite" in lines[0]
    assert out.read_bytes() == b"precious"
    assert _listing(tmp_path) == ["walk.mcap"]


def test_existing_sidecar_is_refused_too(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "walk.truth.json").write_text("{}")
    rc, lines = _run(capsys, "--format", "ros1", "-o", str(tmp_path / "walk.bag"))
    assert rc == 1 and len(lines) == 1 and "walk.truth.json exists" in lines[0]
    assert _listing(tmp_path) == ["walk.truth.json"]


def test_unknown_format_is_a_usage_error(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    rc, lines = _run(capsys, "--format", "rosbag3", "-o", str(tmp_path / "w.mcap"))
    assert rc == 2 and len(lines) == 1 and "unknown format 'rosbag3'" in lines[0]
    assert _listing(tmp_path) == []


@pytest.mark.parametrize("argv, needle", [
    (["--gait", "trot"], "unknown gait"),
    (["--gait", "calibration", "--steps", "3"], "--steps"),
    (["--springs-model", "solid"], "unknown springs model"),
    (["--steps", "0"], "--steps must lie in"),
    (["--encoder-noise-deg", "-1"], "encoder_noise_deg must be >= 0"),
])
def test_bad_options(argv: list[str], needle: str, tmp_path: Path,
                     capsys: pytest.CaptureFixture[str]) -> None:
    rc, lines = _run(capsys, *argv, "-o", str(tmp_path / "w.mcap"))
    assert rc == 2, lines
    assert needle in lines[-1]
    assert not any("Traceback" in line for line in lines)
    assert _listing(tmp_path) == []


def test_bad_springs_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "springs.json"
    bad.write_text(json.dumps({"k_xx": [1.0] * 6, "k_yy": [1.0] * 6, "k_zz": [-5.0] * 6}))
    rc, lines = _run(capsys, "--springs", str(bad), "-o", str(tmp_path / "w.mcap"))
    assert rc == 1 and len(lines) == 1 and "k_zz of leg 1" in lines[0]
    assert _listing(tmp_path) == ["springs.json"]


def test_missing_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, lines = _run(capsys, "-o", str(tmp_path / "nope" / "w.mcap"))
    assert rc == 1 and len(lines) == 1 and "does not exist" in lines[0]
    assert _listing(tmp_path) == []


def test_unwritable_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    if os.geteuid() == 0:  # root writes anywhere a mode allows nothing; /proc refuses everyone
        target = Path("/proc/swaylab-simulate-test.mcap")
    else:
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o555)
        target = locked / "w.mcap"
    rc, lines = _run(capsys, "-o", str(target))
    assert rc == 1 and len(lines) == 1 and "cannot write" in lines[0]
    assert not target.exists()


def test_format_must_fit_the_suffix(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, lines = _run(capsys, "--format", "ros2", "-o", str(tmp_path / "w.mcap"))
    assert rc == 2 and len(lines) == 1 and "does not fit" in lines[0]
    rc, lines = _run(capsys, "--format", "mcap", "-o", str(tmp_path / "w.bag"))
    assert rc == 2 and len(lines) == 1
    assert _listing(tmp_path) == []


@pytest.mark.parametrize("umask", [0o022, 0o077])
@pytest.mark.parametrize(("fmt", "name"), [("mcap", "w.mcap"), ("ros2", "w_bag")])
def test_outputs_get_the_umask_mode(tmp_path: Path, short_sim: Simulation, umask: int,
                                    fmt: str, name: str) -> None:
    old = os.umask(umask)
    try:
        log, npz, js = write_simulation(short_sim, tmp_path / name, fmt)
    finally:
        os.umask(old)
    files = [npz, js, *(sorted(log.iterdir()) if log.is_dir() else [log])]
    for path in files:
        assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask, path
    if log.is_dir():
        assert stat.S_IMODE(log.stat().st_mode) == 0o777 & ~umask
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_overwrite_replaces_only_its_own_earlier_bag(tmp_path: Path,
                                                     short_sim: Simulation) -> None:
    from pipeline.errors import OutputError

    bag = tmp_path / "walk"
    write_simulation(short_sim, bag, "ros2")
    (bag / "stale.txt").write_text("from the earlier run")
    log, _npz, js = write_simulation(short_sim, bag, "ros2", overwrite=True)
    assert not (log / "stale.txt").exists() and (log / "metadata.yaml").is_file()
    js.unlink()  # without its truth sidecar the bag is nobody's output
    with pytest.raises(OutputError, match="did not write"):
        write_simulation(short_sim, bag, "ros2", overwrite=True)
    assert (log / "metadata.yaml").is_file()
