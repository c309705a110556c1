"""The shipped quadruped as a robot: its mass and stand, checked with Pinocchio.

Mass from ``pin.computeTotalMass``; the stand pose inside the limits with every foot on one
horizontal plane below its hip; in the stand, a quarter of the weight on each foot balances
the robot (the free-flyer rows of g(q) - J^T F vanish) and loads every joint well below its
effort limit; the batched gravity torques and contact Jacobians give tau = g(q) - J^T F
as Pinocchio's computeGeneralizedGravity and frame Jacobians do (thesis eq. 2.19).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot, load_robot_file
from pipeline.robot.quadruped import quadruped_robot_file
from tests._support import pinocchio_q

STAND_RATIO_MAX = 0.35
"""The stand's worst torque ratio is 0.27 (the knees: 40 N m of 150 N m; W/4 = 167 N at 0.25 m)."""


@pytest.fixture(scope="module")
def quad() -> Robot:
    return load_robot_file(quadruped_robot_file())


def _contact_jacobians(robot: Robot, data: Any, qq: np.ndarray) -> np.ndarray:
    """(L, 3, nv) Pinocchio Jacobians of the contact points (foot frame - r z), {W}."""
    model = robot.model
    pin.computeJointJacobians(model, data, qq)
    pin.framesForwardKinematics(model, data, qq)
    offset = np.array([0.0, 0.0, -robot.foot_radius_m])
    out = []
    for frame in robot.foot_frames:
        jac6 = pin.getFrameJacobian(model, data, model.getFrameId(frame),
                                    pin.LOCAL_WORLD_ALIGNED)
        out.append(jac6[:3] - pin.skew(offset) @ jac6[3:])
    return np.array(out)


def _stand(robot: Robot) -> np.ndarray:
    """Base pose (7,) of the stand on flat ground z = 0 (feet's contact points at z = 0)."""
    at_origin = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    kin = leg_kinematics(robot, at_origin, robot.stand_q_rad[None])
    pose = at_origin.copy()
    pose[2] = -kin.contact_world_m[0, :, 2].mean()
    return pose


def test_mass_and_legs(quad: Robot) -> None:
    mass = pin.computeTotalMass(quad.model)
    assert 50.0 <= mass <= 90.0
    assert quad.total_mass_kg == pytest.approx(mass, rel=1e-12)
    assert quad.n_legs == 4 and quad.joints_per_leg == 3
    assert quad.leg_names == ("LF", "RF", "LH", "RH")
    assert quad.imu_link == "imu_link" and quad.base_link == "base"
    assert 0.02 <= quad.foot_radius_m <= 0.04
    assert np.all((quad.tau_max_nm >= 80) & (quad.tau_max_nm <= 150))
    assert quad.default_k_zz_n_m is not None and 2e4 <= quad.default_k_zz_n_m <= 1e5


def test_stand_pose(quad: Robot) -> None:
    """Inside the limits by >= 0.5 rad, feet on one plane below the HFE axes, base 0.45 to
    0.55 m above the ground, knees bent."""
    q = quad.stand_q_rad
    assert np.min(q - quad.q_min_rad) >= 0.5 and np.min(quad.q_max_rad - q) >= 0.5
    pose = _stand(quad)
    assert 0.45 <= pose[2] <= 0.55
    data = quad.model.createData()
    qq = pinocchio_q(quad, pose, q)
    pin.framesForwardKinematics(quad.model, data, qq)
    for leg, frame in enumerate(quad.foot_frames):
        foot = data.oMf[quad.model.getFrameId(frame)].translation
        hfe = data.oMi[quad.model.getJointId(quad.joint_names[3 * leg + 1])].translation
        knee = data.oMi[quad.model.getJointId(quad.joint_names[3 * leg + 2])].translation
        assert foot[2] - quad.foot_radius_m == pytest.approx(0.0, abs=1e-12)
        np.testing.assert_allclose(foot[:2], hfe[:2], atol=1e-12)
        # knee bent: off the hip-foot line by more than 0.2 m
        assert abs(knee[0] - hfe[0]) > 0.2


def test_quarter_weight_per_foot_balances_and_is_carried(quad: Robot) -> None:
    """W/4 up on each foot in the stand: Pinocchio's free-flyer rows of g(q) - J^T F are zero
    (sum F = m g, the moments balance: the CoM is over the feet's centroid), and every joint
    torque g(q) - J^T F is at most STAND_RATIO_MAX of its effort limit."""
    pose = _stand(quad)
    qq = pinocchio_q(quad, pose, quad.stand_q_rad)
    data = quad.model.createData()
    g = pin.computeGeneralizedGravity(quad.model, data, qq)
    jac = _contact_jacobians(quad, data, qq)
    force = np.array([0.0, 0.0, quad.weight_n / 4.0])
    tau = g - sum(j.T @ force for j in jac)
    assert np.abs(tau[:6]).max() < 1e-9 * quad.weight_n
    cols = [quad.model.idx_vs[quad.model.getJointId(n)] for n in quad.joint_names]
    ratio = np.abs(tau[cols]) / quad.tau_max_nm
    assert ratio.max() <= STAND_RATIO_MAX
    assert ratio.max() > 0.1  # the knees do carry the weight


def test_torques_match_pinocchio(quad: Robot) -> None:
    """tau = g(q) - J^T F from the batched kernel and from Pinocchio, random poses within the
    limits and random foot forces, to 1e-9 of the largest torque."""
    rng = np.random.default_rng(5)
    n = 50
    q = rng.uniform(quad.q_min_rad, quad.q_max_rad, (n, quad.n_joints))
    quat = rng.normal(size=(n, 4))
    pose = np.concatenate([rng.uniform(-1, 1, (n, 3)),
                           quat / np.linalg.norm(quat, axis=1, keepdims=True)], axis=1)
    forces = rng.normal(scale=200.0, size=(n, quad.n_legs, 3))
    kin = leg_kinematics(quad, pose, q, chunk=16)
    assert kin.jacobian is not None and kin.gravity_torque_nm is not None
    tau = kin.gravity_torque_nm - np.einsum("nlkj,nlk->nlj", kin.jacobian, forces)
    data = quad.model.createData()
    cols = [quad.model.idx_vs[quad.model.getJointId(name)] for name in quad.joint_names]
    ref = []
    for i in range(n):
        qq = pinocchio_q(quad, pose[i], q[i])
        g = pin.computeGeneralizedGravity(quad.model, data, qq)
        jac = _contact_jacobians(quad, data, qq)
        ref.append((g - np.einsum("lkv,lk->v", jac, forces[i]))[cols])
    ref_arr = np.array(ref).reshape(tau.shape)
    assert np.abs(tau - ref_arr).max() <= 1e-9 * np.abs(ref_arr).max()
