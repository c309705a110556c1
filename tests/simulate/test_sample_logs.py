"""The shipped sample_logs: complete, small, readable without swaylab, physically consistent,
and reproducible byte for byte from the command lines in their README."""

from __future__ import annotations

import shlex
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from pipeline.cli.main import main
from pipeline.robot.model import GRAVITY_WORLD_M_S2, Robot
from pipeline.simulate.truth import read_truth, sidecar_paths

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
LOGS = ("walk_reference.mcap", "calibration.mcap", "walk_sway.mcap",
        "walk_reference_ros1.bag", "walk_reference_ros2")


def _commands() -> dict[str, list[str]]:
    """README command lines keyed by the output file name."""
    out = {}
    for line in (SAMPLES / "README.md").read_text().splitlines():
        if line.startswith("swaylab simulate "):
            argv = shlex.split(line)[1:]
            out[Path(argv[argv.index("-o") + 1]).name] = argv
    return out


def _size(p: Path) -> int:
    return sum(f.stat().st_size for f in p.rglob("*") if f.is_file()) if p.is_dir() else (
        p.stat().st_size)


def test_every_log_its_sidecar_and_its_command_are_there() -> None:
    commands = _commands()
    missing = [name for name in LOGS if not (SAMPLES / name).exists()]
    assert not missing, f"sample logs missing: {missing}; run the README commands"
    for name in LOGS:
        for side in sidecar_paths(SAMPLES / name):
            assert side.is_file(), side
        assert name in commands, f"README has no command line for {name}"
    total = sum(_size(p) for p in SAMPLES.iterdir())
    assert total < 20 * 1024 * 1024


@pytest.mark.parametrize("name", LOGS)
def test_sample_log_reads_back_and_matches_its_truth(name: str, athlete: Robot) -> None:
    path = SAMPLES / name
    if not path.exists():
        pytest.fail(f"{path} missing; run the README commands")
    truth, meta = read_truth(path)
    counts: dict[str, int] = {}
    with AnyReader([path]) as reader:
        for conn in reader.connections:
            counts[conn.topic] = counts.get(conn.topic, 0) + conn.msgcount
    assert counts["/joint_states"] == len(truth.t) == meta["n_samples"]
    assert counts["/imu/data"] == meta["n_imu_samples"]
    assert ("/calibration/corner_heights" in counts) == (meta["gait"] == "calibration")
    # the truth forces carry the weight at every sample; the ratios are |tau| / tau_max
    net = truth.forces.sum(axis=1) + athlete.total_mass_kg * GRAVITY_WORLD_M_S2
    assert np.abs(net).max() < 1e-6 * athlete.weight_n
    np.testing.assert_allclose(truth.tau_ratio, np.abs(truth.tau) / athlete.tau_max_nm)
    assert meta["seed"] == 1 and meta["payload_kg"] == 0.0


@pytest.mark.parametrize("name", ["walk_reference.mcap", "calibration.mcap"])
def test_readme_command_reproduces_the_files_byte_for_byte(
        name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = _commands()[name]
    argv[argv.index("-o") + 1] = str(tmp_path / name)
    assert main(argv) == 0, capsys.readouterr().err
    for shipped, fresh in zip((SAMPLES / name, *sidecar_paths(SAMPLES / name)),
                              (tmp_path / name, *sidecar_paths(tmp_path / name)), strict=True):
        assert fresh.read_bytes() == shipped.read_bytes(), (
            f"{shipped.name} differs from a rerun of its README command{_npz_diff(shipped, fresh)}"
            "; if the simulator, planner or statics changed on purpose, regenerate the sample "
            "logs with sample_logs/regenerate.sh")


def _npz_diff(a: Path, b: Path) -> str:
    """For a truth.npz: the largest difference per array (tells solver noise from a change)."""
    if not a.name.endswith(".npz"):
        return ""
    with np.load(a) as za, np.load(b) as zb:
        diffs = {k: float(np.abs(za[k].astype(float) - zb[k].astype(float)).max())
                 for k in za.files if za[k].shape == zb[k].shape}
        shapes = [k for k in za.files if za[k].shape != zb[k].shape]
    return f" (max |difference| per array: {diffs}; other shapes: {shapes})"
