"""The simulator on robots other than ATHLETE (the shipped quadruped, ANYmal C from
example-robot-data, the test quadruped of tests/robot/data): the calibration routine from the
stand is statically stable and scaled to the robot, and the truth of its run and of crawl /
sway walks is checked against Pinocchio built independently from the URDF at every sample:
sum F_z = m g (pin.computeTotalMass), sum F_xy = 0, no moment about the centre of mass
(pin.centerOfMass), tau = g(q) - sum J_foot^T F (pin.computeGeneralizedGravity,
pin.computeFrameJacobian LOCAL_WORLD_ALIGNED at the contact points); the IMU sits on the
robot's IMU link."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from pipeline.gait.stability import static_stability_margin
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import GRAVITY_WORLD_M_S2, Robot
from pipeline.robot.poses import driving_pose, symmetric_footprint
from pipeline.simulate import SimulationConfig, simulate
from pipeline.simulate.errors import SimulationConfigError
from pipeline.simulate.stand_routine import (
    LIFT_FRACTION,
    MARGIN_FRACTION,
    inscribed_centre,
    stand_calibration_plan,
)
from tests.simulate._any_robot import Run, calibration_run, walk_run

ROBOTS = ("quadruped", "anymal", "test_quadruped")
RUNS = (("quadruped", "calibration"), ("anymal", "calibration"),
        ("test_quadruped", "calibration"), ("quadruped", "sway"), ("anymal", "reference"))


@pytest.fixture(scope="module", params=ROBOTS)
def run(request: pytest.FixtureRequest) -> Run:
    return calibration_run(request.param)


@pytest.fixture(scope="module", params=RUNS, ids=["-".join(r) for r in RUNS])
def any_run(request: pytest.FixtureRequest) -> Run:
    which, gait = request.param
    return calibration_run(which) if gait == "calibration" else walk_run(which, gait)


def _pinocchio(robot: Robot, pose: np.ndarray, q: np.ndarray, forces: np.ndarray
               ) -> dict[str, np.ndarray]:
    """Mass, CoM (N, 3), contact points (N, L, 3) and tau = g - sum J^T F (N, J) from a
    Pinocchio model built here from the URDF, sample by sample."""
    assert robot.urdf_path is not None
    model = pin.buildModelFromUrdf(str(robot.urdf_path), pin.JointModelFreeFlyer())
    data = model.createData()
    jids = [model.getJointId(name) for name in robot.joint_names]
    iq = [model.joints[j].idx_q for j in jids]
    iv = [model.joints[j].idx_v for j in jids]
    fids = [model.getFrameId(name) for name in robot.foot_frames]
    offset = np.array([0.0, 0.0, -robot.foot_radius_m])  # contact below the foot, world z
    n, n_legs = len(q), robot.n_legs
    com = np.zeros((n, 3))
    contacts = np.zeros((n, n_legs, 3))
    tau = np.zeros((n, robot.n_joints))
    for i in range(n):
        x = pin.neutral(model)
        x[:7] = pose[i]
        x[iq] = q[i]
        com[i] = pin.centerOfMass(model, data, x)
        pin.framesForwardKinematics(model, data, x)
        g = pin.computeGeneralizedGravity(model, data, x)
        t = g[iv].copy()
        for leg, fid in enumerate(fids):
            contacts[i, leg] = data.oMf[fid].translation + offset
            jac = pin.computeFrameJacobian(model, data, x, fid, pin.LOCAL_WORLD_ALIGNED)
            jac_point = jac[:3] - pin.skew(offset) @ jac[3:]  # v + omega x offset
            t -= jac_point[:, iv].T @ forces[i, leg]
        tau[i] = t
    return {"mass": np.array(pin.computeTotalMass(model)), "com": com, "contacts": contacts,
            "tau": tau}


def test_truth_against_pinocchio_at_every_sample(any_run: Run) -> None:
    run = any_run
    tr = run.sim.truth
    ref = _pinocchio(run.robot, tr.base_pose, tr.q, tr.forces)
    weight = float(ref["mass"]) * -GRAVITY_WORLD_M_S2[2]
    assert weight == pytest.approx(run.robot.weight_n, rel=1e-9)
    total = tr.forces.sum(axis=1)
    assert np.abs(total[:, 2] / weight - 1).max() < 1e-6
    assert np.abs(total[:, :2]).max() < 1e-6 * weight
    # moments about the centre of mass: the spring model's material contact points after
    # sag (point feet: Pinocchio's contact points themselves)
    points = run.sim.physics.compliant.contact_after_m
    if run.robot.foot_radius_m == 0:
        np.testing.assert_allclose(points, ref["contacts"], atol=1e-9)
    moment = np.cross(points - ref["com"][:, None, :], tr.forces).sum(axis=1)
    lever = np.abs(ref["contacts"][..., :2] - ref["com"][:, None, :2]).max()
    assert np.abs(moment).max() < 1e-6 * weight * lever
    scale = np.abs(ref["tau"]).max()
    assert np.abs(tr.tau - ref["tau"]).max() < 1e-6 * scale
    np.testing.assert_allclose(tr.tau_ratio, np.abs(tr.tau) / run.robot.tau_max_nm,
                               rtol=1e-12)
    # a foot lifted well clear of its compression and the sag carries nothing
    lifted = run.sim.physics.lift_m > 0.5 * LIFT_FRACTION * run.sim.physics.base_pose[0, 2]
    assert run.sim.meta["ik_branch_switches"] == []
    assert lifted.any() and not tr.in_contact[lifted].any()
    assert (tr.forces[lifted] == 0).all()


def test_routine_lifts_each_foot_after_a_shift_into_the_others_support(run: Run) -> None:
    robot = run.robot
    plan = stand_calibration_plan(robot)
    base0, _q0 = driving_pose(robot)
    feet = symmetric_footprint(robot)
    height = base0[2]
    lifts = [m for m in plan.moves if m.kind == "lift"]
    assert [m.leg for m in lifts] == list(range(1, robot.n_legs + 1))
    for m in plan.moves:
        for w in (m.start, m.goal):  # IK reached every target, within the limits
            kin = leg_kinematics(robot, w.base_pose[None], w.q_rad[None], jacobians=False,
                                 gravity=False)
            np.testing.assert_allclose(kin.contact_world_m[0], w.contacts_world_m, atol=1e-6)
            assert (w.q_rad >= robot.q_min_rad - 1e-9).all()
            assert (w.q_rad <= robot.q_max_rad + 1e-9).all()
    for lift in lifts:
        before = plan.moves[lift.index - 1]
        assert before.kind == "shift" and before.step == lift.leg
        support = np.ones(robot.n_legs, dtype=bool)
        support[lift.leg - 1] = False
        _centre, radius = inscribed_centre(feet[support, :2])
        for w in (lift.start, lift.goal):
            com = leg_kinematics(robot, w.base_pose[None], w.q_rad[None], jacobians=False,
                                 gravity=False).com_world_m[0]
            margin = static_stability_margin(w.contacts_world_m, support, com)
            assert margin >= MARGIN_FRACTION * radius - 1e-6
        assert lift.goal.lift_m[lift.leg - 1] == pytest.approx(LIFT_FRACTION * height)
    # the truth never leaves the centre of mass outside the loaded feet's support
    ph = run.sim.physics
    for i in range(0, len(ph.q_rad), 10):
        loaded = run.sim.truth.in_contact[i]
        assert static_stability_margin(ph.compliant.contact_after_m[i], loaded,
                                       ph.com_world_m[i]) > 0


def test_imu_reports_its_link_frame(run: Run) -> None:
    """With the IMU's noise and drift off, its attitude is the base's times the IMU link's
    rotation in the base (ANYmal's: 90 deg about z)."""
    quiet = SimulationConfig(seed=1, imu_noise_deg=0.0, yaw_drift_deg_s=0.0, gyro_noise_deg_s=0.0,
                             accel_noise_m_s2=0.0, initial_hold_s=1.0, final_hold_s=1.0)
    plan = stand_calibration_plan(run.robot, legs=(), asymmetric=False)
    sim = simulate(run.robot, plan, run.springs, quiet)
    model = run.robot.model
    link = model.frames[model.getFrameId(run.robot.imu_link)].placement
    base = model.frames[model.getFrameId(run.robot.base_link)].placement
    r_link = Rotation.from_matrix(base.actInv(link).rotation)
    want = Rotation.from_quat(sim.imu_base_pose[:, 3:]) * r_link
    got = Rotation.from_quat(sim.streams.imu.orientation_xyzw)
    assert np.rad2deg((want.inv() * got).magnitude()).max() < 1e-4
    # at rest the accelerometer reads gravity's reaction in the IMU frame
    windows = sim.schedule.still_windows()
    t = sim.imu_clock.t_s
    still = np.flatnonzero([any(a + 0.1 < x < b - 0.1 for a, b in windows) for x in t])
    up = got[still].inv().apply([0.0, 0.0, 9.81])
    np.testing.assert_allclose(sim.streams.imu.linear_acceleration[still], up, atol=2e-3)


def test_inscribed_centre_of_a_right_triangle() -> None:
    """Hand check: legs a, b along the axes, hypotenuse c: the incircle has radius
    (a + b - c) / 2 and its centre at (r, r)."""
    a, b = 0.72, 0.44
    centre, radius = inscribed_centre(np.array([[0.0, 0.0], [a, 0.0], [0.0, b]]))
    r = 0.5 * (a + b - np.hypot(a, b))
    assert radius == pytest.approx(r, abs=1e-9)
    np.testing.assert_allclose(centre, [r, r], atol=1e-9)


def test_a_rig_of_another_corner_count_is_refused_by_the_simulator(run: Run) -> None:
    plan = stand_calibration_plan(run.robot, legs=(), asymmetric=False)
    with pytest.raises(SimulationConfigError, match="one per leg"):
        simulate(run.robot, plan, run.springs, corners_base_m=np.zeros((6, 3)))
