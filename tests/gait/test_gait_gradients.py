"""Analytic derivatives of the sway problem against finite differences and the foundation
(the kinematics of leg instances and their rates: ``tests/robot/test_kinematics_rates.py``)."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.gait import GaitPlan, plan_reference_gait
from pipeline.gait.lp import LPWorkspace
from pipeline.gait.stepproblem import DOF_NAMES, StepProblem
from pipeline.gait.sway import step_problems
from pipeline.gait.swaylp import lp_at, lp_gradient
from pipeline.gait.zistatics import zero_interaction
from pipeline.robot.model import Robot
from pipeline.statics.pose import pose_statics
from pipeline.statics.pseudoinverse import zero_interaction_forces
from tests._support import central_difference

THETA = np.array([0.05, -0.03, 0.02, 0.01, -0.02, 0.03])


@pytest.fixture(scope="module")
def short_plan(athlete: Robot) -> GaitPlan:
    return plan_reference_gait(athlete, distance_m=1.5)


@pytest.fixture(scope="module")
def problem(athlete: Robot, short_plan: GaitPlan) -> StepProblem:
    return step_problems(athlete, short_plan, 3, DOF_NAMES, "lift", 0.05)[0]




def test_reference_evaluation_matches_pose_statics(athlete: Robot, short_plan: GaitPlan,
                                                   problem: StepProblem) -> None:
    e = problem.evaluate(np.zeros(6))
    lift = next(m for m in short_plan.moves if m.step == 3 and m.kind == "lift")
    st = pose_statics(athlete, lift.goal.base_pose, lift.goal.q_rad, loaded=lift.goal.lift_m <= 0)
    assert np.allclose(e.q[:6].ravel(), lift.goal.q_rad, atol=1e-12)
    assert np.allclose(e.tau.ravel(), st.tau_nm[0][problem.loaded_joints], atol=1e-9)
    assert float(np.abs(e.ratio).max()) == pytest.approx(float(st.max_ratio[0]), abs=1e-12)


@pytest.mark.parametrize("name", ["ratio", "limits", "reach", "ssm"])
def test_step_problem_gradients_match_finite_differences(problem: StepProblem, name: str
                                                         ) -> None:
    e = problem.evaluate(THETA)
    analytic = getattr(e, f"d_{name}")
    numeric = central_difference(lambda t: getattr(problem.evaluate(t), name), THETA)
    scale = np.abs(numeric).max()
    assert np.abs(analytic - numeric).max() / scale < 1e-5


def test_zero_interaction_and_its_rate(athlete: Robot) -> None:
    rng = np.random.default_rng(1)
    pts = np.array([[1.6 * np.cos(a), 1.6 * np.sin(a), 0.0]
                    for a in np.radians([30, 90, 150, 210, 330])])
    com = np.array([0.1, -0.05, 1.8])
    f, _ = zero_interaction(pts, com, 8000.0)
    ref = zero_interaction_forces(pts[None], com[None], 8000.0, np.ones((1, 5), bool))[0]
    assert np.allclose(f, ref, atol=1e-9)
    dc = rng.normal(size=(3, 3))
    _, df = zero_interaction(pts, com, 8000.0, None, dc)
    h = 1e-6
    for d in range(3):
        fp, _ = zero_interaction(pts, com + h * dc[d], 8000.0)
        fm, _ = zero_interaction(pts, com - h * dc[d], 8000.0)
        assert np.allclose(df[d], (fp - fm) / (2 * h), atol=1e-4)


@pytest.mark.parametrize("variant", ["tangential", "full"])
def test_lp_envelope_gradient_matches_finite_differences(problem: StepProblem, variant: str
                                                         ) -> None:
    ws = LPWorkspace()
    e = problem.evaluate(THETA)
    sol = lp_at(problem, e, variant, 1.0, ws)
    grad = lp_gradient(problem, e, sol, variant)
    numeric = central_difference(
        lambda t: np.array(lp_at(problem, problem.evaluate(t), variant, 1.0).objective), THETA)
    assert np.abs(grad - numeric).max() / np.abs(numeric).max() < 1e-5


def test_unreachable_trial_points_give_bounded_gradients(problem: StepProblem) -> None:
    """A trial offset that stretches a knee past full reach (clipped IK) must not hand SLSQP
    a singular, astronomically large gradient (it used to: 5e15 for a stretched knee)."""
    far = np.array([0.45, -0.45, 0.0, 0.0, 0.0, 0.3])
    e = problem.evaluate(far)
    assert e.reach.min() < 0  # some waypoint is out of reach here
    for g in (e.d_ratio, e.d_limits, e.d_reach, e.d_ssm):
        assert np.all(np.isfinite(g)) and np.abs(g).max() < 1e3


def test_ssm_at_the_drop_and_its_gradient(athlete: Robot, problem: StepProblem) -> None:
    """The SSM with the stepping leg at its drop (``ssm_extra``): the CoM of that
    configuration from the batched kinematics, and its gradient by finite differences."""
    from pipeline.robot.kinematics import leg_kinematics
    from pipeline.robot.kinematics_rates import leg_frames

    p = problem
    both = StepProblem(athlete, p.ref_pose, p.targets[:6], p.q_ref[:6], p.leg,
                       DOF_NAMES, p.targets[6:], p.q_ref[6:], 0.05, ssm_extra=(0,))
    e = both.evaluate(THETA)
    n_e = len(p.edge_a)
    assert np.allclose(e.ssm[:n_e], p.evaluate(THETA).ssm)
    # the drop configuration's CoM, whole-robot, from the kernel
    q_drop = e.q[:6].copy()
    q_drop[p.leg - 1] = e.q[6]
    com = leg_kinematics(athlete, e.pose[None], q_drop.reshape(1, -1), jacobians=False,
                         gravity=False).com_world_m[0]
    assert leg_frames(athlete, e.pose, q_drop, np.arange(6)).com == pytest.approx(com)
    expect = np.einsum("ei,ei->e", com[None, :2] - p.edge_a, p.edge_n) - 0.05
    assert np.allclose(e.ssm[n_e:], expect, atol=1e-12)
    numeric = central_difference(lambda t: both.evaluate(t).ssm, THETA)
    assert np.abs(e.d_ssm - numeric).max() / np.abs(numeric).max() < 1e-5
