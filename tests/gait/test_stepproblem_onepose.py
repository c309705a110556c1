"""The step problem's one-pose evaluation against the general, batched path it specialises:
scipy's rotation composition for the offset pose, the general branch IK, the batched
kinematics kernel (several poses at once) and the batched zero-interaction statics, on ATHLETE
(closed-form IK) and the quadruped (numerical IK)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.gait import plan_reference_gait
from pipeline.gait.stepproblem import DOF_NAMES, StepProblem, offset_pose, twist_basis
from pipeline.gait.sway import step_problems
from pipeline.gait.zistatics import grasp, zero_interaction
from pipeline.robot.ik import branch_ik
from pipeline.robot.kinematics import chunk_kernel
from pipeline.robot.model import Robot
from pipeline.statics.pseudoinverse import zero_interaction_forces

REL = 1e-12


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.abs(a - b).max() <= REL * max(np.abs(b).max(), 1.0))


def test_offset_pose_and_twists_equal_scipy_rotations() -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        ref = np.concatenate([rng.uniform(-5, 5, 3), Rotation.random(rng=rng).as_quat()])
        theta = rng.uniform(-0.5, 0.5, 6)
        rot = Rotation.from_euler("ZYX", theta[[5, 4, 3]]) * Rotation.from_quat(ref[3:])
        pose = offset_pose(ref, theta)
        assert np.abs(pose[:3] - (ref[:3] + theta[:3])).max() < 1e-15
        assert np.abs(pose[3:] - rot.as_quat()).max() < 1e-15
        _, w = twist_basis(theta, (3, 4, 5))
        rz = Rotation.from_euler("Z", theta[5]).as_matrix()
        ry = Rotation.from_euler("Y", theta[4]).as_matrix()
        assert np.abs(w - np.stack([rz @ ry @ [1, 0, 0], rz @ [0, 1, 0], [0, 0, 1]])).max() < 1e-15


def test_structured_least_norm_forces_equal_the_grasp_matrix_ones() -> None:
    """f from G's structure against the least-norm solution of the explicit (6, 3C) G f = w,
    and the solution balances the weight (force and moment about the CoM)."""
    rng = np.random.default_rng(1)
    for c in (3, 4, 5):
        pts = np.column_stack([rng.uniform(-2, 2, (c, 2)), rng.uniform(-0.1, 0.1, c)])
        com = np.array([0.1, -0.2, 1.5])
        f, _ = zero_interaction(pts, com, 8000.0)
        g = grasp(pts, com)
        w = np.array([0.0, 0.0, 8000.0, 0.0, 0.0, 0.0])
        ref = np.linalg.lstsq(g, w, rcond=None)[0].reshape(-1, 3)
        assert np.abs(f - ref).max() < 1e-9
        assert np.abs(g @ f.ravel() - w).max() < 1e-8


@pytest.fixture(scope="module", params=["athlete", "quadruped"])
def problem(request: pytest.FixtureRequest) -> StepProblem:
    robot: Robot = request.getfixturevalue(request.param)
    return step_problems(robot, plan_reference_gait(robot, distance_m=1.5), 3, DOF_NAMES,
                         "lift", 0.05)[0]


def test_evaluation_equals_the_batched_path(problem: StepProblem) -> None:
    robot = problem.robot
    rng = np.random.default_rng(2)
    ld = np.flatnonzero(problem.loaded)
    for _ in range(4):
        theta = rng.uniform(-0.03, 0.03, 6)
        e = problem.evaluate(theta)
        rot = Rotation.from_euler("ZYX", theta[[5, 4, 3]]) * Rotation.from_quat(
            problem.ref_pose[3:])
        pose = np.concatenate([problem.ref_pose[:3] + theta[:3], rot.as_quat()])
        q, c2 = branch_ik(robot, pose, problem.targets, problem.leg_index, problem.q_ref,
                          problem.branch)
        # the batched kernel: this pose beside another (M = 2 takes the column-mixing walk)
        other = np.concatenate([pose[:3] + 0.1, pose[3:]])
        kin = chunk_kernel(robot, np.stack([pose, other]), np.stack([q.ravel()] * 2), True,
                           True, True, leg_index=problem.leg_index)
        f = zero_interaction_forces(kin["contact"][:1, ld], kin["com"][:1], robot.weight_n,
                                    np.ones((1, len(ld)), bool))[0]
        tau = kin["grav"][0, ld] - np.einsum("cij,ci->cj", kin["jac"][0, ld], f)
        assert _close(e.q, q)
        assert _close(e.pose, pose)
        assert _close(e.frames.origins, kin["origins"][0])
        assert _close(e.frames.contact, kin["contact"][0])
        assert _close(e.com, kin["com"][0])
        assert _close(e.jac, kin["jac"][0, ld])
        assert _close(e.tau_grav, kin["grav"][0, ld])
        assert np.abs(e.forces - f).max() <= 1e-9 * np.abs(f).max()
        assert np.abs(e.ratio - (tau / problem.tau_max).ravel()).max() <= 1e-12
        if problem.closed_form:
            assert _close(e.reach, 1.0 - 0.02 - c2)
