"""Slopes on the shipped quadruped (thesis §3.3.2, §7.5.4; issue 20 on any robot): the 10 deg
NESM optimum against an independent brute-force grid (the IK's angles, Pinocchio's centre
of mass, the per-pose NESM of pipeline.gait.stability), the 14 deg level-chassis knee margins
against the URDF's own geometry through Pinocchio, and sway lowering the peak on 7 deg."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from pipeline.gait.nesmopt import NESM_TIE_M, nesm_optimum_shift
from pipeline.gait.predict import Scenario, predict
from pipeline.gait.reference import plan_reference_gait
from pipeline.gait.skeleton import GaitPlan, Waypoint
from pipeline.gait.slope import Slope, leg_margins, place_on_slope
from pipeline.gait.stability import nesm
from pipeline.robot.ik import solve_ik
from pipeline.robot.model import Robot, load_robot_file
from pipeline.robot.quadruped import quadruped_robot_file
from tests._support import pinocchio_q


@pytest.fixture(scope="module")
def robot() -> Robot:
    return load_robot_file(quadruped_robot_file())


@pytest.fixture(scope="module")
def flat(robot: Robot) -> GaitPlan:
    return plan_reference_gait(robot, distance_m=0.6)


def _grid_nesm(robot: Robot, slope: Slope, w: Waypoint, xy: np.ndarray) -> np.ndarray:
    """NESM (M,) of the start stance with the body shifted by xy (M, 2) along the plane,
    one pose at a time: the IK's angles, Pinocchio's CoM, stability.nesm."""
    model, data = robot.model, robot.model.createData()
    out = []
    for s in xy:
        b = w.base_pose.copy()
        b[:2] += s
        b[2] += np.tan(slope.angle_rad) * (s @ slope.uphill[:2])
        q = solve_ik(robot, b[None], w.contacts_world_m[None], w.q_rad)[0]
        com = pin.centerOfMass(model, data, pinocchio_q(robot, b, q))
        out.append(nesm(w.contacts_world_m, w.lift_m <= 0, np.asarray(com)))
    return np.array(out)


def test_10deg_nesm_optimum_against_a_brute_force_grid(robot: Robot, flat: GaitPlan) -> None:
    sp = place_on_slope(robot, flat, Slope.from_degrees(10.0))
    w = sp.plan.moves[0].start
    assert (w.lift_m <= 0).all()  # the start stance: four feet down
    opt = nesm_optimum_shift(robot, sp.slope, w)
    s = np.linspace(-0.30, 0.30, 121)  # 5 mm, along the uphill direction (+x)
    along = _grid_nesm(robot, sp.slope, w, np.c_[s, np.zeros_like(s)])
    across = _grid_nesm(robot, sp.slope, w, np.c_[np.full(41, opt.shift_xy_m[0]),
                                                  np.linspace(-0.05, 0.05, 41)])
    # the largest NESM agrees with the grid's (the legs' masses tilt the plateau: it is at the
    # downhill end), and the NESM is flat within the tie tolerance over a long run of shifts
    assert opt.nesm_max_m == pytest.approx(along.max(), abs=1e-4)
    tied = s[along >= along.max() - NESM_TIE_M]
    assert np.all(np.diff(tied) < 0.0051)  # one run
    assert opt.tie_uphill_m[0] == pytest.approx(tied[0], abs=0.006)
    assert opt.tie_uphill_m[1] == pytest.approx(tied[-1], abs=0.006)
    assert tied[-1] - tied[0] > 0.2  # the side edges run up the slope: a plateau
    # the optimum: the middle of the tied run, uphill, on the symmetry plane y = 0, where
    # the NESM across the slope peaks
    assert opt.shift_xy_m[0] == pytest.approx(0.5 * (tied[0] + tied[-1]), abs=0.006)
    assert opt.shift_xy_m[0] > 0 and abs(opt.shift_xy_m[1]) < 1e-3
    assert abs(np.linspace(-0.05, 0.05, 41)[int(np.argmax(across))]) <= 0.0026
    assert opt.nesm_optimum_m >= along.max() - NESM_TIE_M


def test_14deg_level_no_leg_at_full_extension(robot: Robot, flat: GaitPlan) -> None:
    sp = place_on_slope(robot, flat, Slope.from_degrees(14.0))
    assert not sp.unreachable.any()
    wps = sp.plan.waypoints()
    base = np.array([w.base_pose for w in wps])
    q = np.array([w.q_rad for w in wps])
    c = np.array([w.contacts_world_m for w in wps])
    reach, limit = leg_margins(robot, base, q, c)
    # the knee margin from the URDF through Pinocchio: hip flexion (HFE) to foot with the
    # knee at its straightest limit, minus that distance at the solved angles
    model, data = robot.model, robot.model.createData()
    n = robot.joints_per_leg
    expect = np.empty_like(reach)
    for i in range(0, len(wps), 7):
        for leg in range(robot.n_legs):
            hfe = model.getJointId(robot.joint_names[leg * n + 1])
            fid = model.getFrameId(robot.foot_frames[leg])
            qq = q[i].copy()
            pin.framesForwardKinematics(model, data, pinocchio_q(robot, base[i], qq))
            now = np.linalg.norm(data.oMf[fid].translation - data.oMi[hfe].translation)
            kfe = leg * n + 2
            lo, hi = robot.q_min_rad[kfe], robot.q_max_rad[kfe]
            qq[kfe] = lo if abs(lo) < abs(hi) else hi
            pin.framesForwardKinematics(model, data, pinocchio_q(robot, base[i], qq))
            full = np.linalg.norm(data.oMf[fid].translation - data.oMi[hfe].translation)
            expect[i, leg] = full - now
        np.testing.assert_allclose(reach[i], expect[i], atol=1e-6)
    # the downhill (hind, x < 0) legs extend furthest, yet keep > 5 cm before full extension;
    # on flat ground every leg keeps 0.18 m
    hind = robot.placement_pos_m[:, 0, 0] < 0
    assert reach[:, hind].min() < reach[:, ~hind].min() - 0.1
    assert reach.min() > 0.05 and limit.min() > 0.3


def test_7deg_sway_lowers_the_peak(robot: Robot) -> None:
    sc = Scenario(distance_m=0.6, payload_kg=0.0, slope=Slope.from_degrees(7.0),
                  approaches=("reference", "sway"), workers=1, with_tolerances=False)
    pred = predict(robot, sc)
    ref, sway = pred.approaches["reference"], pred.approaches["sway"]
    assert not any(m.infeasible for m in ref.cost.moves + sway.cost.moves)
    assert sway.peak < ref.peak
    assert pred.slope is not None and pred.slope["nesm_optimum_shift_m"][0] > 0
