"""The sway optimiser's IK interface for legs without a closed form: the branch solution, its
joint rates and reach-measure rates against finite differences of the numerical IK, and the
step problem's gradients on the shipped quadruped."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.gait.stepproblem import DOF_NAMES, StepProblem, offset_pose, twist_basis
from pipeline.robot.ik import branch_ik, find_branch, solve_ik
from pipeline.robot.ik_numeric import foot_targets
from pipeline.robot.ik_numeric_rates import (
    NumericBranch,
    numeric_ik_rates,
    reach_measure_rates,
)
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.kinematics_rates import frame_rates, leg_frames
from pipeline.robot.model import Robot, load_robot_file
from pipeline.robot.poses import stand_pose
from pipeline.robot.quadruped import quadruped_robot_file
from tests._support import central_difference
from tests.robot._foreign import synthetic_urdf

THETA = np.array([0.012, -0.008, 0.01, 0.02, -0.015, 0.025])
BENT = {2: [0.4, 1.2], 3: [0.0, 0.6, -1.2], 7: [0.1, 0.5, -1.1, 0.2, 0.6, 0.1, 0.3]}


@pytest.fixture(scope="module")
def quad() -> Robot:
    return load_robot_file(quadruped_robot_file())


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("rates")




def _robot(n: int, folder: Path, quadruped: Robot) -> tuple[Robot, np.ndarray]:
    if n == 3:
        return quadruped, np.tile(BENT[3], 4)
    return synthetic_urdf(n, folder, foot_radius_m=0.02), np.tile(BENT[n], 4)


@pytest.mark.parametrize("n", [2, 3, 7])
def test_rates_match_finite_differences_of_the_ik(n: int, folder: Path, quadruped: Robot
                                                  ) -> None:
    robot, q0 = _robot(n, folder, quadruped)
    ref = np.array([0.02, -0.01, 0.4, 0.0, 0.0, 0.0, 1.0])
    targets = leg_kinematics(robot, ref, q0, jacobians=False, gravity=False).contact_world_m[0]
    li = np.arange(4)
    # redundant legs: a reference off the solution, so the null-space multiplier is non-zero
    q_ref = q0.reshape(4, n) + (0.15 if n > 3 else 0.0)
    branch = find_branch(robot, ref, targets, li, q_ref)
    assert isinstance(branch, NumericBranch)

    def solve(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return branch_ik(robot, offset_pose(ref, theta), targets, li, q_ref, branch)

    q, rho = solve(THETA)
    assert np.all(rho < 0.95)  # comfortably inside the workspace
    pose = offset_pose(ref, THETA)
    fr = leg_frames(robot, pose, q, li)
    v, w = twist_basis(THETA, tuple(range(6)))
    qdot = numeric_ik_rates(fr, v, w, foot_targets(robot, targets), q, q_ref)
    d_rho = reach_measure_rates(fr, frame_rates(fr, v, w, qdot))
    fd_q = central_difference(lambda t: solve(t)[0], THETA, axis=0)
    fd_rho = central_difference(lambda t: solve(t)[1], THETA, axis=0)
    assert np.abs(qdot - fd_q).max() < 1e-6 * max(1.0, np.abs(fd_q).max())
    assert np.abs(d_rho - fd_rho).max() < 1e-6 * max(1.0, np.abs(fd_rho).max())
    if n == 3:  # a reached target: the thesis' J dq = -d contact / d offset (foot frame)
        jac = np.cross(fr.axes, fr.foot[:, None, :] - fr.origins).transpose(0, 2, 1)
        body = v[:, None] + np.cross(w[:, None], foot_targets(robot, targets) - pose[:3])
        np.testing.assert_allclose(np.einsum("kij,dkj->dki", jac, qdot), -body, atol=1e-9)


def test_branch_at_the_reference_is_the_reference(quad: Robot) -> None:
    base, q = stand_pose(quad)
    feet = leg_kinematics(quad, base, q, jacobians=False, gravity=False).contact_world_m[0]
    branch = find_branch(quad, base, feet, np.arange(4), q.reshape(4, 3))
    q_b, rho = branch_ik(quad, base, feet, np.arange(4), q.reshape(4, 3), branch)
    np.testing.assert_allclose(q_b, q.reshape(4, 3), atol=1e-10)
    assert np.all(rho < 0.98)


@pytest.fixture(scope="module")
def quad_problem(quad: Robot) -> StepProblem:
    base, q = stand_pose(quad)
    feet = leg_kinematics(quad, base, q, jacobians=False, gravity=False).contact_world_m[0]
    lifted = feet.copy()
    lifted[0, 2] += 0.05  # LF lifted 5 cm (the lift waypoint), its footfall the extra target
    q_lift = solve_ik(quad, base, lifted[None], q)[0]
    return StepProblem(quad, base, lifted, q_lift, 1, DOF_NAMES, feet[:1], q[None, :3],
                       min_ssm_m=0.02)


@pytest.mark.parametrize("name", ["ratio", "limits", "reach", "ssm"])
def test_quadruped_step_problem_gradients_match_finite_differences(quad_problem: StepProblem,
                                                                   name: str) -> None:
    theta = np.array([0.01, -0.01, 0.005, 0.02, -0.01, 0.015])
    e = quad_problem.evaluate(theta)
    assert np.all(e.reach > 0)  # inside the workspace
    analytic = getattr(e, f"d_{name}").T
    numeric = central_difference(lambda t: getattr(quad_problem.evaluate(t), name), theta, axis=0)
    assert np.abs(analytic - numeric).max() / np.abs(numeric).max() < 1e-5


def test_sway_optimiser_shifts_the_quadruped_into_its_support_triangle(
        quad: Robot, quad_problem: StepProblem) -> None:
    """Lifting LF from the stand puts the CoM on the diagonal RF-LH (infeasible at the 0.02 m
    margin); the sway optimiser, on the numerical IK's branch, rates and reach measure, finds
    a feasible offset with lower torque. Checked independently: the strict IK within limits
    and the statics of that pose give the same worst torque ratio."""
    from pipeline.gait.sway import feasibility, optimise_step
    from pipeline.statics.pose import pose_statics

    e_ref = quad_problem.evaluate(np.zeros(6))
    assert e_ref.ssm.min() < 0
    opt = optimise_step(quad_problem, 1, "lift")
    assert opt.status == "optimal" and opt.cost_opt < 0.8 * opt.cost_ref
    e = quad_problem.evaluate(opt.offset)
    assert feasibility(e) >= -1e-6
    q = solve_ik(quad, e.pose, quad_problem.targets[None, :4], e.q[:4].ravel())
    st = pose_statics(quad, e.pose, q, loaded=np.array([False, True, True, True]))
    assert float(st.max_ratio[0]) == pytest.approx(opt.cost_opt, abs=1e-6)
