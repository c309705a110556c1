"""The batched kinematics against Pinocchio's own per-configuration results."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from tests._support import pinocchio_q, random_configurations

TOL = 1e-9


def pinocchio_reference(robot: Robot, pose: np.ndarray, q: np.ndarray) -> dict[str, np.ndarray]:
    """Contact points, contact Jacobians, gravity torques and CoM, one configuration at a
    time, from Pinocchio (framesForwardKinematics, getFrameJacobian, computeGeneralizedGravity,
    centerOfMass)."""
    model = robot.model
    data = model.createData()
    jids = [model.getJointId(n) for n in robot.joint_names]
    n_legs, n = robot.n_legs, robot.joints_per_leg
    out = {k: [] for k in ("contact", "jac", "grav", "com")}
    offset = np.array([0.0, 0.0, -robot.wheel_radius_m])
    mass_model = pin.computeTotalMass(model)
    for i in range(len(q)):
        qq = pinocchio_q(robot, pose[i], q[i])
        pin.computeJointJacobians(model, data, qq)
        pin.framesForwardKinematics(model, data, qq)
        grav = pin.computeGeneralizedGravity(model, data, qq)
        com = pin.centerOfMass(model, data, qq)
        # payload at the chassis: add it to the CoM by hand (Pinocchio's model has none)
        base = data.oMi[1]
        pay = base.act(robot.payload_com_base_m)
        com = (com * mass_model + robot.payload_kg * pay) / (mass_model + robot.payload_kg)
        contacts, jacs, gravs = [], [], []
        for leg, frame in enumerate(robot.foot_frames):
            fid = model.getFrameId(frame)
            contacts.append(data.oMf[fid].translation + offset)
            jac6 = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            cols = [model.idx_vs[jids[leg * n + k]] for k in range(n)]
            # shift the wheel-centre frame Jacobian to the contact point on the foot link
            jacs.append(jac6[:3, cols] - pin.skew(offset) @ jac6[3:, cols])
            gravs.append(grav[cols])
        out["contact"].append(contacts)
        out["jac"].append(jacs)
        out["grav"].append(gravs)
        out["com"].append(com)
    ref = {k: np.array(v) for k, v in out.items()}
    assert ref["jac"].shape == (len(q), n_legs, 3, n)
    return ref


@pytest.mark.parametrize("robot_name", ["athlete", "quadruped"])
def test_kinematics_match_pinocchio(robot_name: str, request: pytest.FixtureRequest) -> None:
    robot = request.getfixturevalue(robot_name)
    pose, q = random_configurations(robot, 220, seed=1)
    ref = pinocchio_reference(robot, pose, q)
    kin = leg_kinematics(robot, pose, q, chunk=64)
    assert np.abs(kin.contact_world_m - ref["contact"]).max() < TOL
    assert np.abs(kin.jacobian - ref["jac"]).max() < TOL
    assert np.abs(kin.gravity_torque_nm - ref["grav"]).max() < TOL
    assert np.abs(kin.com_world_m - ref["com"]).max() < TOL


def test_payload_moves_com_but_not_gravity_torques(athlete: Robot) -> None:
    pose, q = random_configurations(athlete, 30, seed=2)
    loaded = athlete.with_payload(300.0)
    ref = pinocchio_reference(loaded, pose, q)
    kin0 = leg_kinematics(athlete, pose, q)
    kin1 = leg_kinematics(loaded, pose, q)
    assert np.abs(kin1.com_world_m - ref["com"]).max() < TOL
    assert np.abs(kin1.com_world_m - kin0.com_world_m).max() > 1e-3
    np.testing.assert_allclose(kin1.gravity_torque_nm, kin0.gravity_torque_nm, atol=1e-12)


def test_chunking_does_not_change_results(athlete: Robot) -> None:
    """Chunks of several samples give the very same numbers; the last chunk of one sample
    goes through the one-pose kernel (:mod:`pipeline.robot.kinematics_one`): the same maths,
    equal to rounding."""
    pose, q = random_configurations(athlete, 101, seed=3)
    whole = leg_kinematics(athlete, pose, q, chunk=1000, frames=True)
    parts = leg_kinematics(athlete, pose, q, chunk=10, frames=True)
    for name in ("contact_world_m", "jacobian", "gravity_torque_nm", "com_world_m",
                 "joint_origin_world_m", "joint_axis_world"):
        a, b = getattr(whole, name), getattr(parts, name)
        np.testing.assert_array_equal(a[:100], b[:100])
        np.testing.assert_allclose(a[100:], b[100:], rtol=0, atol=1e-12 * np.abs(a).max())


def test_jacobian_is_derivative_of_material_contact_point(athlete: Robot) -> None:
    """J dq moves the point of the foot link that touches the ground (finite differences)."""
    pose, q = random_configurations(athlete, 5, seed=4)
    kin = leg_kinematics(athlete, pose, q, frames=True)
    h = 1e-7
    for j in range(athlete.n_joints):
        leg, k = divmod(j, athlete.joints_per_leg)
        dq = np.zeros_like(q)
        dq[:, j] = h
        kin_p = leg_kinematics(athlete, pose, q + dq)
        # the material point rides with the foot link: wheel centre plus the rotated offset
        # (for a pure rotation about joint k that is axis x (contact - origin))
        moved = kin_p.foot_world_m[:, leg] - kin.foot_world_m[:, leg]
        axis = kin.joint_axis_world[:, leg, k]
        offset = kin.contact_world_m[:, leg] - kin.foot_world_m[:, leg]
        expected = moved + h * np.cross(axis, offset)
        np.testing.assert_allclose(kin.jacobian[:, leg, :, k] * h, expected, atol=1e-12)
