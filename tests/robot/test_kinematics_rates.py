"""Leg-instance kinematics and their first-order rates: instances against the batched kernel of
whole configurations, link centres of mass against Pinocchio, rates against finite
differences of the kinematics themselves."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.kinematics_rates import (
    contact_jacobian_rates,
    frame_rates,
    gravity_torque_rates,
    leg_frames,
    robot_com_rate,
)
from pipeline.robot.model import Robot
from tests._support import pinocchio_q, random_configurations


def test_link_centres_of_mass_match_pinocchio(athlete: Robot) -> None:
    pose, q = random_configurations(athlete, 5, seed=4)
    kin = leg_kinematics(athlete, pose, q, frames=True)
    assert kin.link_com_world_m is not None
    model = athlete.model
    data = model.createData()
    n = athlete.joints_per_leg
    for i in range(len(q)):
        pin.forwardKinematics(model, data, pinocchio_q(athlete, pose[i], q[i]))
        for j, name in enumerate(athlete.joint_names):
            jid = model.getJointId(name)
            com = data.oMi[jid].act(model.inertias[jid].lever)
            np.testing.assert_allclose(kin.link_com_world_m[i, j // n, j % n], com, atol=1e-9)


def test_leg_instances_equal_whole_configurations(athlete: Robot) -> None:
    """Six legs plus two extra instances of leg 3 at other angles: every instance equals the
    kernel's result for a whole configuration in which leg 3 has those angles."""
    pose, q = random_configurations(athlete, 3, seed=8)
    base = pose[0] / np.r_[1, 1, 1, [np.linalg.norm(pose[0, 3:])] * 4]
    q_legs = np.concatenate([q[0].reshape(6, 6), q[1].reshape(6, 6)[2:3],
                             q[2].reshape(6, 6)[2:3]])
    leg_index = np.array([0, 1, 2, 3, 4, 5, 2, 2])
    fr = leg_frames(athlete, base, q_legs, leg_index)
    for inst in (0, 2, 5, 6, 7):
        full = q[0].copy()
        full[12:18] = q_legs[inst] if inst >= 6 else full[12:18]
        kin = leg_kinematics(athlete, base, full[None], frames=True)
        li = leg_index[inst]
        np.testing.assert_allclose(fr.contact[inst], kin.contact_world_m[0, li], atol=1e-12)
        np.testing.assert_allclose(fr.jacobian[inst], kin.jacobian[0, li], atol=1e-12)
        np.testing.assert_allclose(fr.gravity_torque[inst], kin.gravity_torque_nm[0, li],
                                   atol=1e-9)
        np.testing.assert_allclose(fr.link_com[inst], kin.link_com_world_m[0, li], atol=1e-12)
        if inst < 6:
            np.testing.assert_allclose(fr.com, kin.com_world_m[0], atol=1e-12)


@pytest.mark.parametrize("payload_kg", [0.0, 150.0])
def test_rates_match_finite_differences(athlete: Robot, payload_kg: float) -> None:
    robot = athlete.with_payload(payload_kg)
    rng = np.random.default_rng(2)
    _, q = random_configurations(robot, 1, seed=3)
    q_legs = q[0].reshape(6, 6)
    base = np.array([0.2, -0.1, 1.9, 0.05, -0.02, 0.3, 0.95])
    base[3:] /= np.linalg.norm(base[3:])
    leg_index = np.arange(6)
    v, w = rng.normal(size=(2, 3)), rng.normal(size=(2, 3))
    qdot = rng.normal(size=(2, 6, 6))
    fr = leg_frames(robot, base, q_legs, leg_index)
    rt = frame_rates(fr, v, w, qdot)
    h = 1e-6

    def moved(t: float, d: int) -> object:
        from scipy.spatial.transform import Rotation

        rot = Rotation.from_rotvec(t * w[d]) * Rotation.from_quat(base[3:])
        b = np.concatenate([base[:3] + t * v[d], rot.as_quat()])
        return leg_frames(robot, b, q_legs + t * qdot[d], leg_index)

    for d in range(2):
        p, m = moved(h, d), moved(-h, d)
        for name, analytic in (("contact", rt.d_contact[d]), ("origins", rt.d_origins[d]),
                               ("axes", rt.d_axes[d]), ("link_com", rt.d_link_com[d]),
                               ("com", robot_com_rate(robot, fr, rt, v, w)[d]),
                               ("gravity_torque", gravity_torque_rates(robot, fr, rt)[d]),
                               ("jacobian", contact_jacobian_rates(fr, rt)[d])):
            numeric = (getattr(p, name) - getattr(m, name)) / (2 * h)
            np.testing.assert_allclose(analytic, numeric, atol=1e-5 * max(1.0, np.abs(
                numeric).max()), err_msg=name)
