"""Property: every spring-mass solution of a reachable pose balances the robot's weight."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.robot.ik import solve_ik
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import default_robot
from pipeline.robot.poses import driving_pose, symmetric_footprint
from pipeline.robot.rotations import pose_from_rpy
from pipeline.statics.compliant import solve_compliant
from pipeline.statics.springs import KGF_N, Springs

ROBOT = default_robot()
_, Q0 = driving_pose(ROBOT)


@settings(max_examples=40, deadline=None)
@given(
    payload=st.floats(0.0, 600.0),
    k_kgf_mm=st.lists(st.floats(3.0, 5.0), min_size=6, max_size=6),
    leg=st.integers(0, 5),
    lift=st.floats(0.0, 0.1),
    offset=st.tuples(st.floats(-0.08, 0.08), st.floats(-0.08, 0.08), st.floats(-0.05, 0.05)),
    tweel=st.booleans(),
)
def test_spring_solution_balances_weight(payload: float, k_kgf_mm: list[float], leg: int,
                                         lift: float, offset: tuple[float, float, float],
                                         tweel: bool) -> None:
    robot = ROBOT.with_payload(payload)
    pose = pose_from_rpy(np.array([[offset[0], offset[1], 2.0]]),
                         np.array([[0.0, 0.0, offset[2]]]))
    feet = symmetric_footprint(robot)[None].copy()
    feet[0, leg, 2] += lift
    q = solve_ik(robot, pose, feet, Q0)
    kin = leg_kinematics(robot, pose, q, jacobians=False, gravity=False)
    k = np.array(k_kgf_mm) * KGF_N * 1e3
    springs = Springs.tweel(6) if tweel else Springs.create(6, k, k, k)
    lifts = np.zeros((1, 6))
    lifts[0, leg] = lift
    res = solve_compliant(kin.contact_world_m, kin.com_world_m, robot.weight_n, springs, lifts)
    f = res.forces_world_n[0]
    com_after = kin.com_world_m[0] + res.sag_translation_m[0]
    assert np.abs(f.sum(axis=0) - [0.0, 0.0, robot.weight_n]).max() < 1e-6 * robot.weight_n
    moment = np.cross(res.contact_after_m[0] - com_after, f).sum(axis=0)
    assert np.abs(moment).max() < 1e-6 * robot.weight_n
    assert (f[:, 2] >= 0).all()
    assert not res.in_contact[0, leg] or f[leg, 2] > 0
