"""The truth of a simulated run is the spring-mass model at the sagged pose: equilibrium at
every sample, torques equal to an independent Pinocchio recomputation, consistent contacts."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import GRAVITY_WORLD_M_S2, Robot
from pipeline.simulate.run import Simulation
from pipeline.statics.springs import Springs
from tests.simulate._plans import LIFT_M


def test_forces_balance_weight_and_moments_at_every_sample(tiny_sim: Simulation,
                                                           athlete: Robot) -> None:
    ph = tiny_sim.physics
    f = tiny_sim.truth.forces
    w = athlete.weight_n
    net = f.sum(axis=1) + athlete.total_mass_kg * GRAVITY_WORLD_M_S2
    # moments about the CoM after sag, forces at the contact points after sag
    com = ph.com_world_m
    moment = np.cross(ph.compliant.contact_after_m - com[:, None, :], f).sum(axis=1)
    assert np.abs(net).max() < 1e-6 * w
    assert np.abs(moment).max() < 1e-6 * w
    # the CoM after sag is the commanded CoM moved by the sag translation (rigid body)
    np.testing.assert_allclose(com, ph.com_commanded_m + ph.compliant.sag_translation_m,
                               atol=1e-9)
    # the truth pose's kinematic contact points (wheel centre - radius along world z) differ
    # from the model's tire material points only by the wheel radius times the sag tilt
    kin = leg_kinematics(athlete, tiny_sim.truth.base_pose, tiny_sim.truth.q,
                         jacobians=False, gravity=False)
    tilt = np.linalg.norm(ph.compliant.sag_rotvec_rad, axis=1)
    gap = np.linalg.norm(kin.contact_world_m - ph.compliant.contact_after_m, axis=2)
    assert np.all(gap <= athlete.wheel_radius_m * tilt[:, None] * 1.01 + 1e-9)


def _pinocchio_tau(robot: Robot, pose: np.ndarray, q: np.ndarray,
                   forces: np.ndarray) -> np.ndarray:
    """tau = g(q) - J_c^T F with Pinocchio (generalized gravity, frame Jacobians shifted to
    the tire contact point), one sample at a time."""
    model = robot.model
    data = model.createData()
    jids = [model.getJointId(n) for n in robot.joint_names]
    n = robot.joints_per_leg
    offset = np.array([0.0, 0.0, -robot.wheel_radius_m])
    out = np.zeros((len(q), robot.n_joints))
    for i in range(len(q)):
        qq = pin.neutral(model)
        qq[:7] = pose[i]
        for j, jid in enumerate(jids):
            qq[model.idx_qs[jid]] = q[i, j]
        pin.computeJointJacobians(model, data, qq)
        pin.framesForwardKinematics(model, data, qq)
        grav = pin.computeGeneralizedGravity(model, data, qq)
        for leg, frame in enumerate(robot.foot_frames):
            fid = model.getFrameId(frame)
            jac6 = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            cols = [model.idx_vs[jids[leg * n + k]] for k in range(n)]
            jac = jac6[:3, cols] - pin.skew(offset) @ jac6[3:, cols]
            out[i, leg * n:(leg + 1) * n] = grav[cols] - jac.T @ forces[i, leg]
    return out


def test_truth_torques_match_pinocchio_at_the_truth_pose(tiny_sim: Simulation,
                                                         athlete: Robot) -> None:
    tr = tiny_sim.truth
    rows = np.linspace(0, len(tr.t) - 1, 40).astype(int)
    moving = np.flatnonzero(tiny_sim.physics.move_index >= 0)
    rows = np.unique(np.r_[rows, moving[:: max(1, len(moving) // 20)]])
    ref = _pinocchio_tau(athlete, tr.base_pose[rows], tr.q[rows], tr.forces[rows])
    assert np.abs(tr.tau[rows] - ref).max() < 1e-6
    np.testing.assert_allclose(tr.tau_ratio, np.abs(tr.tau) / athlete.tau_max_nm, rtol=1e-12)
    # evaluating at the commanded pose instead would differ measurably (sag matters)
    ref_cmd = _pinocchio_tau(athlete, tiny_sim.physics.base_pose_commanded[rows], tr.q[rows],
                             tr.forces[rows])
    assert np.abs(ref_cmd - ref).max() > 1e-3


def test_sag_is_a_spring_compression_and_the_lifted_foot_carries_nothing(
        tiny_sim: Simulation, springs: Springs, athlete: Robot) -> None:
    ph = tiny_sim.physics
    tr = tiny_sim.truth
    comp = ph.compliant.compression_m
    # linear tires: f_z = k_zz x compression on every loaded foot; no pull, no load when off
    np.testing.assert_allclose(tr.forces[..., 2],
                               np.where(tr.in_contact, springs.k_zz_n_per_m * comp, 0.0),
                               atol=1e-6)
    assert (tr.forces[..., 2] >= 0).all()
    assert (tr.forces[~tr.in_contact] == 0).all()
    # leg 1 is fully lifted during the swing; all feet are loaded while all are planted
    swing = ph.move_index == 1
    assert swing.any() and not tr.in_contact[swing, 0].any()
    np.testing.assert_allclose(ph.lift_m[swing, 0], LIFT_M, atol=1e-9)
    still = tiny_sim.schedule.is_still(tiny_sim.joint_clock.t_s)
    assert tr.in_contact[still & (ph.lift_m.max(axis=1) == 0)].all()
    # the body sags by about weight / sum(k_zz) (a few cm) and the quaternions are unit
    sag_z = tr.base_pose[:, 2] - ph.base_pose_commanded[:, 2]
    expected = -athlete.weight_n / springs.k_zz_n_per_m.sum()
    assert np.all(sag_z < 0)
    assert abs(np.median(sag_z) / expected - 1) < 0.25
    np.testing.assert_allclose(np.linalg.norm(tr.base_pose[:, 3:], axis=1), 1.0, atol=1e-12)


def test_partial_lift_transfers_load_smoothly(tiny_sim: Simulation) -> None:
    """During the lift the foot's load falls continuously from its planted value to zero."""
    ph = tiny_sim.physics
    lift = ph.move_index == 0
    fz = tiny_sim.truth.forces[lift, 0, 2]
    assert fz[0] > 1000 and fz[-1] == 0
    assert np.all(np.diff(fz) <= 1e-6)
    assert np.abs(np.diff(fz)).max() < 0.2 * fz[0]


def test_commanded_feet_follow_the_plan(tiny_sim: Simulation, athlete: Robot) -> None:
    ph = tiny_sim.physics
    kin = leg_kinematics(athlete, ph.base_pose_commanded, ph.q_rad, jacobians=False,
                         gravity=False)
    # IK reached the interpolated targets; planted feet stay on the ground
    np.testing.assert_allclose(kin.contact_world_m, ph.contacts_commanded_m, atol=1e-9)
    assert np.abs(ph.contacts_commanded_m[:, 1:, 2]).max() < 1e-9
    # joint angles are smooth (no IK branch flips) and within limits
    assert np.abs(np.diff(ph.q_rad, axis=0)).max() < 0.02
    assert (ph.q_rad >= athlete.q_min_rad - 1e-9).all()
    assert (ph.q_rad <= athlete.q_max_rad + 1e-9).all()
