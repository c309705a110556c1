"""Sequential LP of the sway + LP steps (thesis §6.3.3, §6.4.3-6.4.4): its linearised epigraph
predicts the true LP optimum to second order, and on a short walk its step optima are
feasible, never worse than their start, as good as a tightly converged SLSQP (within
TOL_PT points) and reached with at most 1/2.5 of the cost evaluations of the maxiter-20 SLSQP."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.gait import GaitPlan, plan_reference_gait
from pipeline.gait.lp import LPWorkspace
from pipeline.gait.stepproblem import StepProblem
from pipeline.gait.sway import (
    FEAS_TOL,
    StepOptimum,
    feasibility,
    offset_bounds,
    optimise_step,
    step_problems,
)
from pipeline.gait.swaylp import lp_at, optimise_step_lp
from pipeline.gait.swayslp import subproblem
from pipeline.robot.model import Robot

STEPS = [1, 3]
VARIANTS = ("tangential", "full")
TOL_PT = 0.05
"""Largest excess (torque-ratio points) of the SLP optimum over the converged SLSQP's; the
issue's budget per step is 0.1 point."""


@pytest.fixture(scope="module")
def problems(athlete: Robot) -> list[tuple[StepProblem, int, np.ndarray]]:
    """(problem, step, zero-interaction seed offset (D,)) of a few steps of a 1.5 m walk,
    seeded as predict seeds them."""
    ref: GaitPlan = plan_reference_gait(athlete, distance_m=1.5)
    out = []
    for step in STEPS:
        prob = step_problems(athlete, ref, step, ("x", "y", "yaw"), "lift", 0.05)[0]
        zi = optimise_step(prob, step, "lift")
        out.append((prob, step, zi.offset[list(prob.dof_idx)]))
    return out


@pytest.fixture(scope="module")
def optima(problems: list[tuple[StepProblem, int, np.ndarray]]
           ) -> dict[tuple[int, str, str], StepOptimum]:
    """Per (step, variant, method): the SLP ("slp"), today's SLSQP ("slsqp", maxiter 20)
    and a tightly converged SLSQP ("converged", maxiter 300, ftol 1e-12)."""
    got = {}
    for prob, step, seed in problems:
        for v in VARIANTS:
            got[step, v, "slp"] = optimise_step_lp(prob, step, "lift", variant=v, x0=seed)
            got[step, v, "slsqp"] = optimise_step_lp(prob, step, "lift", variant=v, x0=seed,
                                                     method="slsqp")
            got[step, v, "converged"] = optimise_step_lp(
                prob, step, "lift", variant=v, x0=seed, method="slsqp", maxiter=300,
                ftol=1e-12)
    return got


@pytest.mark.parametrize("variant", VARIANTS)
def test_subproblem_predicts_the_lp_optimum_to_second_order(
        problems: list[tuple[StepProblem, int, np.ndarray]], variant: str) -> None:
    """The model LP's optimum over a trust region of radius r, against the true LP optimum at
    the step it chose: the error falls as r^2 (halving r quarters it), well below the
    decrease the model predicts."""
    prob, _, seed = problems[0]
    e = prob.evaluate(seed)
    sol = lp_at(prob, e, variant, 1.0)
    box = np.array([hi for _, hi in offset_bounds(prob)])
    g = np.concatenate([e.limits, e.reach, e.ssm])
    errors, decreases = [], []
    for r in (0.02, 0.01, 0.005):
        model = subproblem(prob, e, sol, variant, 1.0, -r * box, r * box, np.zeros(len(g)))
        sub = LPWorkspace().solve(model, e.tau_grav, e.jac, prob.tau_max)
        assert sub.status == "optimal"
        true = lp_at(prob, prob.evaluate(seed + sub.x[-prob.n_dof:]), variant, 1.0)
        errors.append(abs(true.objective - sub.objective))
        decreases.append(sol.objective - sub.objective)
    assert decreases[-1] > 0  # the seed is not yet the LP optimum
    assert errors[1] < 0.35 * errors[0] and errors[2] < 0.35 * errors[1]
    assert all(err < 0.2 * dec for err, dec in zip(errors, decreases, strict=True))


def test_slp_optima_are_feasible_and_no_worse_than_their_start(
        problems: list[tuple[StepProblem, int, np.ndarray]],
        optima: dict[tuple[int, str, str], StepOptimum]) -> None:
    for prob, step, seed in problems:
        for v in VARIANTS:
            o = optima[step, v, "slp"]
            theta = o.offset[list(prob.dof_idx)]
            e = prob.evaluate(theta)
            assert feasibility(e) >= -FEAS_TOL
            # the cost is the LP of the returned pose, re-evaluated
            assert lp_at(prob, e, v, 1.0).t == pytest.approx(o.cost_opt, abs=1e-6)
            start = lp_at(prob, prob.evaluate(seed), v, 1.0).t
            assert o.cost_opt <= min(o.cost_ref, start) + 1e-12
            assert o.cost_opt < start  # the seed is not the LP's optimum: the SLP improved it


def test_slp_matches_a_converged_sqp_with_fewer_evaluations(
        optima: dict[tuple[int, str, str], StepOptimum]) -> None:
    slp_fev = old_fev = 0
    for step in STEPS:
        for v in VARIANTS:
            new, old = optima[step, v, "slp"], optima[step, v, "slsqp"]
            best = optima[step, v, "converged"]
            assert new.cost_opt <= best.cost_opt + TOL_PT / 100
            assert new.cost_opt <= old.cost_opt + TOL_PT / 100
            slp_fev += new.nfev
            old_fev += old.nfev
    assert 2.5 * slp_fev <= old_fev
