"""Logs whose names differ, through every log-reading command (issue 16 item 2).

Copies of the shipped walk and calibration run are rewritten (with the ``mcap`` writer and
rosbags' CDR serialiser, :mod:`tests.cli._renamed`) under a site's names: topics
``/athlete/joint_states`` and ``/xsens/imu``, joints ``L1_HY`` ... Each command, given the
mapping (a ``--mapping`` file or the flags), must produce the same numbers as on the original
log; a default topic the log lacks is replaced by its only topic of that type, and said; two
candidates are an error naming both and the flag; every hint names an option the command takes.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader

from pipeline.cli.main import build_parser, main
from pipeline.fileio.springs_file import read_springs_file
from tests.cli._renamed import SITE_NAMES, rewrite_mcap

ROOT = Path(__file__).resolve().parents[2]
WALK = ROOT / "sample_logs" / "walk_reference.mcap"
CAL = ROOT / "sample_logs" / "calibration.mcap"
SITE_TOPICS = {"/joint_states": "/athlete/joint_states", "/imu/data": "/xsens/imu"}
SITE_CAL_TOPICS = {**SITE_TOPICS, "/calibration/corner_heights": "/rig/corners",
                   "/calibration/tire_compression": "/rig/tires"}
LOG_COMMANDS = ("run", "estimate", "calibrate", "batch", "export", "ingest")
FLAGS = ["--joint-states", "/athlete/joint_states", "--imu", "/xsens/imu",
         "--joint-names", ",".join(SITE_NAMES.values())]


def _main(*argv: Any) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def tmp(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("renamed")


@pytest.fixture(scope="module")
def plain_walk(tmp: Path) -> Path:
    """The walk rewritten by the same writer, names unchanged: what the copies must match."""
    return rewrite_mcap(WALK, tmp / "walk.mcap")


@pytest.fixture(scope="module")
def library_estimate(plain_walk: Path) -> Any:
    """The plain walk estimated in memory (as run and batch do), default springs."""
    from pipeline.estimate import estimate
    from pipeline.ingest import ingest
    from pipeline.robot.model import default_robot

    return estimate(ingest(plain_walk), default_robot())


@pytest.fixture(scope="module")
def site_walk(tmp: Path) -> Path:
    """The walk with the site's topic and joint names."""
    return rewrite_mcap(WALK, tmp / "site_walk.mcap", topics=SITE_TOPICS, joints=SITE_NAMES)


@pytest.fixture(scope="module")
def site_toml(tmp: Path) -> Path:
    rows = "\n".join(f'{log} = "{robot}"' for robot, log in SITE_NAMES.items())
    path = tmp / "site.toml"
    path.write_text('[topics]\njoint_states = "/athlete/joint_states"\nimu = "/xsens/imu"\n'
                    'corner_heights = "/rig/corners"\ntire_compression = "/rig/tires"\n\n'
                    f"[joint_names]\n{rows}\n")
    return path


@pytest.fixture(scope="module")
def original_estimate(tmp: Path, plain_walk: Path) -> Path:
    code, _, err = _main("estimate", plain_walk, "-o", tmp / "est_original")
    assert code == 0, err
    return tmp / "est_original"


def _npz(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def _same_estimate(a: Path, b: Path) -> None:
    za, zb = _npz(a / "estimate.npz"), _npz(b / "estimate.npz")
    assert za.keys() == zb.keys()
    for key in za:
        assert np.array_equal(za[key], zb[key], equal_nan=key != "joint_names"), key
    assert (a / "moves.csv").read_text() == (b / "moves.csv").read_text()


@pytest.mark.parametrize("how", ["mapping", "flags"])
def test_estimate_of_the_renamed_walk_is_the_original_one(
        how: str, tmp: Path, site_walk: Path, site_toml: Path, original_estimate: Path) -> None:
    opts = ["--mapping", site_toml] if how == "mapping" else FLAGS
    code, _, err = _main("estimate", site_walk, "-o", tmp / f"est_{how}", *opts)
    assert code == 0, err
    _same_estimate(original_estimate, tmp / f"est_{how}")
    names = json.loads((tmp / f"est_{how}" / "estimate.json").read_text())["joint_names"]
    assert names[:2] == ["leg1_hip_yaw", "leg1_hip_pitch"]  # the robot's names, not the log's


def test_run_of_the_renamed_walk_has_the_original_numbers(
        tmp: Path, site_walk: Path, site_toml: Path, library_estimate: Any) -> None:
    code, out, err = _main("run", "--reference", site_walk, "--mapping", site_toml,
                           "--approaches", "reference,sway", "--capacity", "none",
                           "-o", tmp / "run")
    assert code == 0, err
    doc = json.loads((tmp / "run" / "results.json").read_text())
    steps = doc["reference"]["steps"]
    assert len(steps) == len(library_estimate.steps) == 8
    for s, e in zip(steps, library_estimate.steps, strict=True):
        assert s["leg"] == e.leg and s["critical_joint"] == e.critical_joint
        assert s["estimated_peak"] == pytest.approx(e.peak_tau_ratio, abs=1e-12)
        assert s["measured_peak"] == pytest.approx(e.peak_tau_ratio_measured, abs=1e-12)
    assert out.strip().splitlines()[-1].startswith("verdict: ")


def test_calibrate_of_the_renamed_run_fits_the_original_springs(
        tmp: Path, site_toml: Path) -> None:
    site_cal = rewrite_mcap(CAL, tmp / "site_cal.mcap", topics=SITE_CAL_TOPICS,
                            joints=SITE_NAMES)
    plain_cal = rewrite_mcap(CAL, tmp / "cal.mcap")
    assert _main("calibrate", plain_cal, "-o", tmp / "cal_original.toml")[0] == 0
    code, _, err = _main("calibrate", site_cal, "-o", tmp / "cal_site.toml", "--mapping",
                         site_toml)
    assert code == 0, err
    a = read_springs_file(tmp / "cal_original.toml", 6).springs
    b = read_springs_file(tmp / "cal_site.toml", 6).springs
    assert np.array_equal(a.k_zz_n_per_m, b.k_zz_n_per_m)
    assert np.array_equal(a.k_xx_n_per_m, b.k_xx_n_per_m)


def _estimate_messages(path: Path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {}
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages():
            if channel.topic.startswith("/swaylab/"):
                out.setdefault(channel.topic, []).append(bytes(message.data))
    return out


def test_export_of_the_renamed_walk_carries_the_original_estimate(
        tmp: Path, plain_walk: Path, site_walk: Path) -> None:
    assert _main("export", plain_walk, "-o", tmp / "original.mcap")[0] == 0
    code, _, err = _main("export", site_walk, "-o", tmp / "site.mcap", *FLAGS)
    assert code == 0, err
    a, b = _estimate_messages(tmp / "original.mcap"), _estimate_messages(tmp / "site.mcap")
    assert a.keys() == b.keys() and "/swaylab/max_torque_ratio" in a
    for topic in a:
        assert a[topic] == b[topic], topic


def test_batch_of_the_renamed_walk_and_a_rerun_with_another_mapping(
        tmp: Path, site_walk: Path, site_toml: Path, library_estimate: Any) -> None:
    out = tmp / "batch"
    code, _, err = _main("batch", site_walk, "-o", out, "--mapping", site_toml,
                         "--workers", "1")
    assert code == 0, err
    row = json.loads(next((out / "logs").glob("*/row.json")).read_text())
    moves = library_estimate.moves
    assert row["status"] == "ok"
    assert row["peak_tau_ratio"] == pytest.approx(max(m.peak_tau_ratio for m in moves),
                                                  abs=1e-12)
    assert row["peak_tau_ratio_measured"] == pytest.approx(
        max(m.peak_tau_ratio_measured for m in moves), abs=1e-12)
    # the same mapping given as flags: the same settings, the log is reused
    ranges = ["--corner-heights", "/rig/corners", "--tire-compression", "/rig/tires"]
    code, stdout, err = _main("batch", site_walk, "-o", out, *FLAGS, *ranges, "--workers", "1")
    assert code == 0 and "1 reused" in stdout, err
    # another mapping: refused, naming what changed, not silently skipped
    code, _, err = _main("batch", site_walk, "-o", out, *FLAGS[:4], *ranges, "--workers", "1")
    assert code != 0 and "joint names" in err and len(err.strip().splitlines()) == 1


def test_a_default_topic_the_log_lacks_is_its_only_topic_of_that_type(
        tmp: Path, original_estimate: Path) -> None:
    moved = rewrite_mcap(WALK, tmp / "moved.mcap", topics=SITE_TOPICS)
    code, out, _ = _main("inspect", moved)
    assert code == 0
    assert ("note: /xsens/imu (sensor_msgs/Imu): used as the IMU topic, the default /imu/data "
            "is absent") in out
    assert re.search(r"joint_states\s+/athlete/joint_states\s+found", out)
    code, out, err = _main("estimate", moved, "-o", tmp / "est_moved")
    assert code == 0, err
    assert "/athlete/joint_states (sensor_msgs/JointState): used as the joint states" in out
    _same_estimate(original_estimate, tmp / "est_moved")


def test_two_candidates_are_an_error_naming_them_and_the_flag(tmp: Path) -> None:
    two = rewrite_mcap(WALK, tmp / "two_imus.mcap", topics={"/imu/data": "/xsens/imu"},
                       copies={"/imu/data": "/imu/raw"})
    code, _, err = _main("estimate", two, "-o", tmp / "est_two")
    assert code == 1
    line, = err.strip().splitlines()
    assert "/imu/raw, /xsens/imu" in line and "pass --imu" in line
    code, out, _ = _main("inspect", two)
    assert code == 0 and "problem: no IMU topic /imu/data" in out
    assert _main("estimate", two, "-o", tmp / "est_two", "--imu", "/xsens/imu")[0] == 0


def _options(command: str) -> set[str]:
    sub = build_parser(command)._subparsers._group_actions[0].choices[command]  # type: ignore[union-attr]
    return {s for a in sub._actions for s in a.option_strings}


@pytest.mark.parametrize("command", LOG_COMMANDS)
def test_every_hint_names_an_option_of_the_command(command: str, tmp: Path,
                                                    site_walk: Path) -> None:
    """Without the mapping the renamed walk cannot be read; the one-line error's hints are
    options of the command that printed it, and the command accepts the mapping options."""
    out = tmp / f"hint_{command}"
    argv: dict[str, list[Any]] = {
        "run": ["run", "--reference", site_walk, "-o", out],
        "estimate": ["estimate", site_walk, "-o", out],
        "calibrate": ["calibrate", site_walk, "-o", out.with_suffix(".toml")],
        "batch": ["batch", site_walk, "-o", out, "--calibration", site_walk],
        "export": ["export", site_walk, "-o", out.with_suffix(".mcap")],
        "ingest": ["ingest", site_walk, "-o", out.with_suffix(".npz")]}
    code, _, err = _main(*argv[command])
    assert code != 0
    line, = err.strip().splitlines()
    hints = set(re.findall(r"(?<![\w-])--[a-z][a-z-]*", line))
    assert "--joint-names" in hints, line
    assert hints <= _options(command), (hints - _options(command), line)
    assert {"--mapping", "--joint-states", "--imu", "--joint-names"} <= _options(command)
