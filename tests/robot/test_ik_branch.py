"""The fixed-target branch IK (:class:`pipeline.robot.ik_branch.BranchIK`) against the general
:func:`pipeline.robot.ik.branch_ik` and against the forward kinematics it inverts."""

from __future__ import annotations

import numpy as np

from pipeline.robot.ik import Branch, branch_ik, find_branch
from pipeline.robot.ik_branch import BranchIK
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.kinematics_one import quat_matrix
from pipeline.robot.kinematics_rates import leg_frames
from pipeline.robot.model import Robot
from pipeline.robot.poses import stand_pose
from pipeline.robot.rotations import pose_from_rpy


def _stance(robot: Robot, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A base pose (7,) near the stand, the contacts (K, 3) {W} of random angles about the stand
    angles for six legs plus two more instances of legs 1 and 4, their leg indices and angles."""
    rng = np.random.default_rng(seed)
    base, q_stand = stand_pose(robot)
    li = np.array([0, 1, 2, 3, 4, 5, 0, 3])
    q = np.clip(q_stand.reshape(6, 6)[li] + rng.uniform(-0.3, 0.3, (len(li), 6)),
                robot.q_min_rad.reshape(6, 6)[li], robot.q_max_rad.reshape(6, 6)[li])
    pose = pose_from_rpy(base[:3], rng.uniform(-0.05, 0.05, 3))[0]
    contacts = np.concatenate([
        leg_kinematics(robot, pose, q[:6].reshape(1, -1), jacobians=False,
                       gravity=False).contact_world_m[0],
        *(leg_kinematics(robot, pose, np.tile(q[k], 6)[None], jacobians=False,
                         gravity=False).contact_world_m[0, li[k]][None] for k in (6, 7))])
    return pose, contacts, li, q


def test_branch_ik_with_fixed_targets_equals_the_general_one(athlete: Robot) -> None:
    pose, contacts, li, q = _stance(athlete, 1)
    rng = np.random.default_rng(3)
    branches = [find_branch(athlete, pose, contacts, li, q)]
    branches += [Branch(psi_flip=rng.random(len(li)) < 0.5,
                        knee_sign=rng.choice([-1.0, 1.0], len(li)),
                        ankle_flip=rng.choice([-1.0, 1.0], len(li))) for _ in range(3)]
    for branch in branches:
        assert isinstance(branch, Branch)
        fast = BranchIK(athlete, contacts, li, q, branch)
        for _ in range(5):
            moved = pose_from_rpy(pose[:3] + rng.uniform(-0.1, 0.1, 3),
                                  rng.uniform(-0.1, 0.1, 3))[0]
            q_ref, c2_ref = branch_ik(athlete, moved, contacts, li, q, branch)
            q_new, c2_new = fast.solve(quat_matrix(moved[3:]), moved[:3])
            assert np.abs(q_new - q_ref).max() < 1e-12
            assert np.abs(c2_new - c2_ref).max() < 1e-12


def test_branch_ik_reaches_its_targets(athlete: Robot) -> None:
    """At moved body poses the angles put every tire back on its target (forward kinematics
    of the solution) with the foot link vertical (the ankle straight above the wheel centre,
    the closed form's foot-link policy)."""
    pose, contacts, li, q = _stance(athlete, 2)
    branch = find_branch(athlete, pose, contacts, li, q)
    assert isinstance(branch, Branch)
    fast = BranchIK(athlete, contacts, li, q, branch)
    rng = np.random.default_rng(4)
    for _ in range(3):
        moved = pose_from_rpy(pose[:3] + rng.uniform(-0.05, 0.05, 3),
                              rng.uniform(-0.05, 0.05, 3))[0]
        q_m, c2 = fast.solve(quat_matrix(moved[3:]), moved[:3])
        assert np.all(np.abs(c2) < 1.0)
        fr = leg_frames(athlete, moved, q_m, li)
        assert np.abs(fr.contact - contacts).max() < 1e-9
        assert np.abs(fr.origins[:, 4, :2] - fr.foot[:, :2]).max() < 1e-9
