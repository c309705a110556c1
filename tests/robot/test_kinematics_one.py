"""The one-pose chain walk (:mod:`pipeline.robot.kinematics_one`) against the batched kernel
(several poses at once, the column-mixing walk) and against Pinocchio, on ATHLETE and the
quadruped, with leg instances that repeat a leg (as the sway optimiser's do)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from pipeline.robot.kinematics import chunk_kernel
from pipeline.robot.kinematics_one import quat_matrix
from pipeline.robot.model import Robot
from pipeline.robot.rotations import check_base_pose
from tests._support import pinocchio_q, random_configurations

REL = 1e-12


@pytest.mark.parametrize("robot_name", ["athlete", "quadruped"])
def test_one_pose_equals_the_batched_kernel(robot_name: str, request: pytest.FixtureRequest
                                            ) -> None:
    robot: Robot = request.getfixturevalue(robot_name)
    li = np.array([*range(robot.n_legs), 0, 2, 2])
    rng = np.random.default_rng(7)
    pose = check_base_pose(random_configurations(robot, 6, seed=5)[0])
    q = rng.uniform(np.tile(robot.q_min_rad.reshape(robot.n_legs, -1)[li].ravel(), (6, 1)),
                    np.tile(robot.q_max_rad.reshape(robot.n_legs, -1)[li].ravel(), (6, 1)))
    batched = chunk_kernel(robot, pose, q, True, True, True, leg_index=li)
    for i in range(len(pose)):
        one = chunk_kernel(robot, pose[i:i + 1], q[i:i + 1], True, True, True, leg_index=li)
        assert set(one) == set(batched)
        for key, value in one.items():
            ref = batched[key][i]
            assert value.shape == (1, *ref.shape)
            assert np.abs(value[0] - ref).max() <= REL * np.abs(ref).max(), key


@pytest.mark.parametrize("robot_name", ["athlete", "quadruped"])
def test_one_pose_matches_pinocchio(robot_name: str, request: pytest.FixtureRequest) -> None:
    """Foot-frame origins, joint origins and the CoM of single poses against Pinocchio's
    frame and joint placements."""
    robot: Robot = request.getfixturevalue(robot_name)
    model = robot.model
    data = model.createData()
    mass = pin.computeTotalMass(model)
    n = robot.joints_per_leg
    poses, qs = random_configurations(robot, 8, seed=11)
    for pose, q in zip(check_base_pose(poses), qs, strict=True):
        o = chunk_kernel(robot, pose[None], q[None], False, False, True)
        qq = pinocchio_q(robot, pose, q)
        pin.framesForwardKinematics(model, data, qq)
        com = pin.centerOfMass(model, data, qq)
        pay = data.oMi[1].act(robot.payload_com_base_m)
        com = (com * mass + robot.payload_kg * pay) / (mass + robot.payload_kg)
        assert np.abs(o["com"][0] - com).max() < 1e-9
        for leg, frame in enumerate(robot.foot_frames):
            foot = data.oMf[model.getFrameId(frame)].translation
            assert np.abs(o["foot"][0, leg] - foot).max() < 1e-9
            for k in range(n):
                jid = model.getJointId(robot.joint_names[leg * n + k])
                assert np.abs(o["origins"][0, leg, k] - data.oMi[jid].translation).max() < 1e-9


def test_quaternion_matrix_is_a_rotation_matching_pinocchio() -> None:
    rng = np.random.default_rng(2)
    for quat in rng.normal(size=(20, 4)):
        mat = quat_matrix(quat)
        unit = quat / np.linalg.norm(quat)
        ref = pin.Quaternion(unit[3], unit[0], unit[1], unit[2]).toRotationMatrix()
        assert np.abs(mat - ref).max() < 1e-14
        assert np.abs(mat @ mat.T - np.eye(3)).max() < 1e-14
