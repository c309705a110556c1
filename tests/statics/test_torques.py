"""Joint torques tau = tau_grav - J^T F: a hand-checked case, Pinocchio, the critical joint."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.statics.torques import critical_joint, joint_torques, torque_ratios
from tests._support import pinocchio_q

G = 9.81


def test_horizontal_leg_holding_a_weight_by_hand(athlete: Robot) -> None:
    """Leg 1 stretched out horizontally (all joints 0), chassis level, the ground pushing the
    contact point up with 1000 N. Lever arms from the assumed
    link table (pipeline/robot/athlete.py), by hand."""
    base = np.array([0.0, 0.0, 2.0, 0, 0, 0, 1.0])
    q = np.zeros(36)
    kin = leg_kinematics(athlete, base, q)
    forces = np.zeros((1, 6, 3))
    forces[0, 0, 2] = 1000.0
    tau = joint_torques(kin.gravity_torque_nm, kin.jacobian, forces)[0, :6]
    # hip pitch: the contact point is 0.674 + 0.448 + 0.506 = 1.628 m out from the HP axis;
    # the ground pushes the foot up, so the motor must push down: +1.628 * 1000 N m.
    # Its own leg's weight pulls down: thigh 26 kg at 0.337, knee link 12 at 0.724,
    # shank 20 at 0.898, ankle link 10 at 1.172, foot 28 at 1.628 m -> -g * sum(m x).
    grav_hp = -G * (26 * 0.337 + 12 * 0.724 + 20 * 0.898 + 10 * 1.172 + 28 * 1.628)
    assert tau[1] == pytest.approx(1.628 * 1000.0 + grav_hp, rel=1e-12)
    # knee pitch: 0.448 + 0.506 = 0.954 m; links beyond it: knee link 12 at 0.05,
    # shank 20 at 0.224, ankle link 10 at 0.498, foot 28 at 0.954 m
    grav_kp = -G * (12 * 0.05 + 20 * 0.224 + 10 * 0.498 + 28 * 0.954)
    assert tau[2] == pytest.approx(0.954 * 1000.0 + grav_kp, rel=1e-12)
    # ankle pitch: 0.506 m, foot 28 kg at 0.506 and ankle link 10 at 0.05
    assert tau[4] == pytest.approx(0.506 * 1000.0 - G * (10 * 0.05 + 28 * 0.506), rel=1e-12)
    # hip yaw (vertical axis) and the roll joints (axes along the leg) feel nothing
    np.testing.assert_allclose(tau[[0, 3, 5]], 0.0, atol=1e-9)


def test_torques_match_pinocchio_rnea_with_external_forces(athlete: Robot) -> None:
    """Static RNEA with the contact forces as external forces equals tau_grav - J^T F."""
    rng = np.random.default_rng(31)
    model = athlete.model
    data = model.createData()
    n = 20
    q = rng.uniform(athlete.q_min_rad, athlete.q_max_rad, (n, 36))
    pose = np.concatenate([rng.normal(size=(n, 3)), rng.normal(size=(n, 4))], 1)
    forces = rng.normal(scale=500.0, size=(n, 6, 3))
    kin = leg_kinematics(athlete, pose, q)
    tau = joint_torques(kin.gravity_torque_nm, kin.jacobian, forces)
    jids = [model.getJointId(nm) for nm in athlete.joint_names]
    for i in range(n):
        qq = pinocchio_q(athlete, pose[i], q[i])
        pin.framesForwardKinematics(model, data, qq)
        fext = pin.StdVec_Force()
        for _ in range(model.njoints):
            fext.append(pin.Force.Zero())
        for leg, frame in enumerate(athlete.foot_frames):
            fr = model.frames[model.getFrameId(frame)]
            o_m_j = data.oMi[fr.parentJoint]
            point = kin.contact_world_m[i, leg]
            # a pure force at the contact point, expressed in the parent joint's frame
            f_world = pin.Force(forces[i, leg], np.cross(point, forces[i, leg]))
            fext[fr.parentJoint] += o_m_j.actInv(f_world)
        ref = pin.rnea(model, data, qq, np.zeros(model.nv), np.zeros(model.nv), fext)
        cols = [model.idx_vs[jid] for jid in jids]
        np.testing.assert_allclose(tau[i], ref[cols], atol=1e-8)


def test_critical_joint_ignores_unloaded_legs() -> None:
    ratio = np.array([[0.9, 0.1, 0.2, 0.3, 0.4, 0.5]])  # 3 legs x 2 joints
    loaded = np.array([[False, True, True]])
    crit = critical_joint(ratio, loaded, 2)
    assert crit.joint_index[0] == 5 and crit.max_ratio[0] == 0.5
    np.testing.assert_allclose(torque_ratios(np.array([[-10.0, 5.0]]), np.array([20.0, 10.0])),
                               [[0.5, 0.5]])
