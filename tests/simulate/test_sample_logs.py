"""The shipped sample_logs: complete, small, readable without swaylab, physically consistent,
and reproducible from the command lines in their README: the same streams and the same truth
on any machine, within the tolerances stated below (not the same bytes)."""

from __future__ import annotations

import dataclasses
import math
import shlex
from pathlib import Path
from typing import Any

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
    """README command lines keyed by the output's path in sample_logs/ (``calibration.mcap``,
    ``quadruped/calibration.mcap``)."""
    out = {}
    for line in (SAMPLES / "README.md").read_text().splitlines():
        if line.startswith("swaylab simulate "):
            argv = shlex.split(line)[1:]
            out[Path(argv[argv.index("-o") + 1]).relative_to("sample_logs").as_posix()] = argv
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
    total = sum(_size(p) for p in SAMPLES.iterdir() if p.name != "quadruped")
    assert total < 20 * 1024 * 1024  # ATHLETE's; the quadruped's: tests/job/test_job_quadruped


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


# What "reproduces" means (sample_logs/README.md): a rerun on any machine gives the same streams
# and the same truth, not the same bytes. The truth comes out of trigonometry and linear solves
# whose last bits differ between CPUs and BLAS builds (1e-11 N on the forces); a sensor reading
# is that truth plus seeded noise, rounded to the sensor's resolution, so a truth value that
# sits on a rounding boundary can move one reading by one resolution step.
READING_RESOLUTION = {  # message field -> the simulator's setting of its resolution (truth.json)
    "position": "encoder_resolution_rad", "velocity": "velocity_resolution_rad_s",
    "effort": "torque_resolution_nm", "orientation": "quaternion_resolution",
    "angular_velocity": "gyro_resolution_rad_s",
    "linear_acceleration": "accel_resolution_m_s2"}
STAMP_TOLERANCE_NS = 1000  # header stamps and log times: 1 us
MAX_MOVED_READINGS = 1e-3  # at most this fraction of a field's readings moved by one step
FLOAT32_RTOL = 1e-6  # unquantised float32 fields (Range.range): a few float32 steps
TRUTH_RTOL, TRUTH_ATOL = 1e-9, 1e-9  # truth arrays and truth.json numbers (SI units)


@pytest.mark.parametrize("name", ["walk_reference.mcap", "calibration.mcap",
                                  "quadruped/walk_reference.mcap", "quadruped/calibration.mcap"])
def test_readme_command_reproduces_the_streams_and_the_truth(
        name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = _commands()[name]
    fresh_log = tmp_path / Path(name).name
    argv[argv.index("-o") + 1] = str(fresh_log)
    assert main(argv) == 0, capsys.readouterr().err
    hint = ("; if the simulator, planner or statics changed on purpose, regenerate the sample "
            "logs with sample_logs/regenerate.sh")
    shipped_meta = read_truth(SAMPLES / name)[1]
    _assert_json_close(read_truth(fresh_log)[1], shipped_meta, f"{name}.truth.json", hint)
    npz = (sidecar_paths(fresh_log)[0], sidecar_paths(SAMPLES / name)[0])
    with np.load(npz[0]) as fresh_npz, np.load(npz[1]) as shipped_npz:
        assert sorted(fresh_npz.files) == sorted(shipped_npz.files), hint
        for key in shipped_npz.files:
            a, b = fresh_npz[key], shipped_npz[key]
            if b.dtype == bool:
                assert np.array_equal(a, b), f"truth {key} differs{hint}"
            else:
                np.testing.assert_allclose(a, b, rtol=TRUTH_RTOL, atol=TRUTH_ATOL,
                                           err_msg=f"truth {key}{hint}")
    config = shipped_meta["config"]
    fresh, shipped = _streams(fresh_log), _streams(SAMPLES / name)
    assert fresh.keys() == shipped.keys(), hint
    for topic, fields in shipped.items():
        assert fresh[topic].keys() == fields.keys(), topic
        for key, want in fields.items():
            got, where = fresh[topic][key], f"{topic} {key}{hint}"
            assert got.shape == want.shape, where
            if want.dtype.kind in "OUSb" or (want.dtype.kind in "iu" and not _is_time(key)):
                assert np.array_equal(got, want), where
            elif _is_time(key):
                assert np.abs(got - want).max(initial=0) <= STAMP_TOLERANCE_NS, where
            elif key.split(".")[0] in READING_RESOLUTION:
                step = float(config[READING_RESOLUTION[key.split(".")[0]]])
                moved = np.abs(got - want)
                assert moved.max(initial=0) <= step * (1 + 1e-9), where
                assert np.mean(moved > 0) <= MAX_MOVED_READINGS, where
            else:
                np.testing.assert_allclose(got, want, rtol=FLOAT32_RTOL, err_msg=where)


def _is_time(key: str) -> bool:
    return key == "log_time" or key.endswith("stamp")


def _flatten(msg: Any, prefix: str, out: dict[str, Any]) -> None:
    """A deserialised message as {dotted field: value}; a Time becomes its integer ns."""
    for field in dataclasses.fields(msg):
        value, key = getattr(msg, field.name), f"{prefix}{field.name}"
        if hasattr(value, "sec") and hasattr(value, "nanosec"):
            out[key] = int(value.sec) * 1_000_000_000 + int(value.nanosec)
        elif dataclasses.is_dataclass(value):
            _flatten(value, f"{key}.", out)
        else:
            out[key] = value


def _streams(path: Path) -> dict[str, dict[str, np.ndarray]]:
    """Every topic's messages read back with rosbags, each field stacked over the messages."""
    rows: dict[str, list[dict[str, Any]]] = {}
    with AnyReader([path]) as reader:
        for conn, log_time_ns, raw in reader.messages():
            flat: dict[str, Any] = {"log_time": log_time_ns}
            _flatten(reader.deserialize(raw, conn.msgtype), "", flat)
            rows.setdefault(conn.topic, []).append(flat)
    out: dict[str, dict[str, np.ndarray]] = {}
    for topic, msgs in rows.items():
        out[topic] = {}
        for key in msgs[0]:
            values = [m[key] for m in msgs]
            kind = object if isinstance(values[0], (str, list)) else None
            out[topic][key] = np.array(values, dtype=kind)
    return out


def _assert_json_close(got: Any, want: Any, where: str, hint: str) -> None:
    """Same keys, same strings, numbers within TRUTH_RTOL / TRUTH_ATOL."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and got.keys() == want.keys(), f"{where}{hint}"
        for k in want:
            _assert_json_close(got[k], want[k], f"{where}.{k}", hint)
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), f"{where}{hint}"
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            _assert_json_close(g, w, f"{where}[{i}]", hint)
    elif isinstance(want, float) and not isinstance(want, bool):
        assert isinstance(got, (int, float)), f"{where}{hint}"
        assert math.isclose(got, want, rel_tol=TRUTH_RTOL, abs_tol=TRUTH_ATOL), (
            f"{where}: {got!r} != {want!r}{hint}")
    else:
        assert got == want, f"{where}: {got!r} != {want!r}{hint}"
