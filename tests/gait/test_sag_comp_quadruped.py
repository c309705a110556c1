"""The sag-compensating gait (thesis §7.3-7.4) on the shipped quadruped: the compensated plan
holds the chassis where the standing robot sagged to and level (the spring-mass solution at
every waypoint), the compensating sway gait peaks below the compensating reference, the
simulator levels the truth chassis once the lifted foot has unloaded (it dips while the foot
unloads, the position-controlled legs levelling after), and the estimator calls a brakes walk
``brakes`` and the compensating walk ``sag_compensating``, every lift, swing and plant found
(the planted legs' body motion that begins as the foot unloads belongs to the lift)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.estimate.sagmode import walk_modes
from pipeline.gait.evaluate import plan_geometry
from pipeline.gait.predict import Scenario, predict
from pipeline.gait.sagcomp import compensate_plan
from pipeline.robot.model import Robot, load_robot_file
from pipeline.robot.quadruped import quadruped_robot_file
from pipeline.simulate import build_plan, true_springs
from pipeline.statics.pose import pose_statics
from pipeline.statics.springs import Springs
from tests._support import assert_levelled_after_each_lift, brakes_and_compensating_logs


@pytest.fixture(scope="module")
def robot() -> Robot:
    return load_robot_file(quadruped_robot_file())


def test_compensated_plan_holds_the_standing_pose(robot: Robot) -> None:
    plan = build_plan(robot, "reference", n_steps=2)
    assert robot.default_k_zz_n_m is not None
    springs = Springs.uniform(robot.n_legs, robot.default_k_zz_n_m)
    comp, err = compensate_plan(robot, plan, springs)
    assert err.max() < 1e-8
    w0 = plan.moves[0].start
    standing = pose_statics(robot, w0.base_pose, w0.q_rad[None], springs=springs,
                            lift_m=np.zeros((1, robot.n_legs))).base_pose_used[0]
    held = plan_geometry(robot, comp, springs).base_pose_used
    planned = np.array([m.goal.base_pose for m in plan.moves])
    np.testing.assert_allclose(held[:, :3] - planned[:, :3],
                               np.tile(standing[:3] - w0.base_pose[:3], (len(held), 1)),
                               atol=1e-8)
    np.testing.assert_allclose(held[:, 3:5], 0.0, atol=1e-8)
    # W/4 on 5e4 N/m: the standing robot sags ~3.3 mm; with the brakes a lift sags it more
    assert 2e-3 < w0.base_pose[2] - standing[2] < 5e-3
    sagged = plan_geometry(robot, plan, springs).base_pose_used
    assert np.abs(sagged[:, 2] - held[:, 2]).max() > 5e-4


def test_compensating_sway_below_compensating_reference(robot: Robot) -> None:
    assert robot.default_k_zz_n_m is not None
    sc = Scenario(distance_m=0.8, payload_kg=0.0, sag_compensation=True,
                  approaches=("reference", "sway"),
                  springs=Springs.uniform(robot.n_legs, robot.default_k_zz_n_m), workers=1,
                  with_tolerances=False)
    pred = predict(robot, sc)
    ref, sway = pred.approaches["reference"], pred.approaches["sway"]
    assert not any(m.infeasible for m in ref.cost.moves + sway.cost.moves)
    assert sway.peak < ref.peak < 1.0


@pytest.fixture(scope="module")
def logs(robot: Robot, tmp_path_factory: pytest.TempPathFactory) -> dict:
    plan = build_plan(robot, "reference", n_steps=2)
    assert robot.default_k_zz_n_m is not None
    springs = true_springs(robot.n_legs, np.random.default_rng(2),
                           nominal_k_n_per_m=robot.default_k_zz_n_m)
    return brakes_and_compensating_logs(robot, plan, springs,
                                        Path(tmp_path_factory.mktemp("sagq")))


def test_simulator_levels_the_chassis_once_the_foot_is_off(logs: dict) -> None:
    assert assert_levelled_after_each_lift(logs[True][0], min_dip_m=5e-4) == 2


def test_estimator_calls_the_brakes_walk_brakes(logs: dict) -> None:
    (w,) = walk_modes(logs[False][1])
    assert w["mode"] == "brakes" and w["lifts"] == 2
    assert w["max_dz_m"] > 1e-3 and w["max_tilt_rad"] > 1e-2  # measured 2.9 mm, 17 mrad


def test_estimator_calls_the_compensating_walk_compensating(logs: dict) -> None:
    _, est = logs[True]
    assert [(m.kind, m.leg) for m in est.moves if m.kind != "shift"] == [
        (k, leg) for leg in (4, 2) for k in ("lift", "swing", "plant")]
    (w,) = walk_modes(est)
    assert w["mode"] == "sag_compensating" and w["lifts"] == 2
    assert w["max_dz_m"] < 1e-3 and w["max_tilt_rad"] < 1e-3  # measured 0.02 mm, 0.16 mrad
    assert w["max_dip_m"] > 5e-4  # the levelling lags the unloading foot (2.8 mm)
