"""The bridge from a walk's estimate to the planner's footfalls: the commanded (pre-sag) body
pose recovered from a sagged one, checked against the simulator's plan and truth."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.estimate import estimate
from pipeline.ingest import ingest
from pipeline.job.errors import RunInputError
from pipeline.job.footfalls import footfalls_from_estimate
from pipeline.robot.model import default_robot
from pipeline.statics.sag import compression_m, presag_pose
from pipeline.statics.springs import Springs

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"


def _truth(name: str) -> tuple[dict, dict, Springs]:
    js = json.loads((SAMPLES / f"{name}.truth.json").read_text())
    npz = dict(np.load(SAMPLES / f"{name}.truth.npz"))
    sp = js["springs"]
    return js, npz, Springs.create(6, np.array(sp["k_xx"]), np.array(sp["k_yy"]),
                                   np.array(sp["k_zz"]))


def _tilt_deg(pose: np.ndarray) -> float:
    z = Rotation.from_quat(pose[3:]).apply([0.0, 0.0, 1.0])
    return float(np.degrees(np.arccos(np.clip(z[2], -1, 1))))


def test_presag_pose_recovers_the_commanded_pose_of_the_plan() -> None:
    js, npz, springs = _truth("walk_reference")
    start = js["plan"]["moves"][0]["start"]
    commanded = np.array(start["base_pose"])
    contacts = np.array(start["contacts_world_m"])
    sagged = npz["base_pose"][0]
    assert commanded[2] - sagged[2] > 0.03  # the tires really sag (the test can fail)
    assert _tilt_deg(sagged) > 0.05  # unequal springs tilt the sagged body
    got = presag_pose(sagged, contacts, npz["forces"][0], npz["in_contact"][0], springs)
    assert got[2] == pytest.approx(commanded[2], abs=1e-3)
    assert _tilt_deg(got) < 0.01  # the commanded body is level


def test_two_stage_compression_is_continuous_and_stiffer_beyond_the_break() -> None:
    sp = Springs.create(2, 1.0e4, 1.0e4, 7.5 * 9806.65, k_zz2=40 * 9806.65,
                        f_break_n=500 * 9.80665)
    fb = 500 * 9.80665
    d = compression_m(np.array([fb, fb + 1000.0]), sp)
    assert d[0] == pytest.approx(fb / (7.5 * 9806.65))
    assert d[1] - d[0] == pytest.approx(1000.0 / (40 * 9806.65))


def test_a_walk_without_steps_is_one_clear_error() -> None:
    robot = default_robot()
    _, _, springs = _truth("walk_reference")
    est = estimate(ingest(SAMPLES / "walk_reference.mcap", joint_names=robot.joint_names),
                   robot, springs=springs)
    feet = footfalls_from_estimate(est, walk="walk_reference.mcap")
    assert [s.leg for s in feet.steps] == [6, 5, 4, 1, 2, 3, 6, 5]
    with pytest.raises(RunInputError, match=r"walk_reference\.mcap: no steps found"):
        footfalls_from_estimate(dataclasses.replace(est, steps=()), walk="walk_reference.mcap")
