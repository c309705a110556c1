"""Sway + LP: the body offset of each step chosen to minimise the LP optimum (thesis §6.3.3,
§6.4.3-6.4.4).

In: a :class:`~pipeline.gait.stepproblem.StepProblem` (its reachability, joint-limit and SSM
constraints), the LP variant (``"tangential"``: normal forces pinned to the zero-interaction
solution at the offset pose; ``"full"``) and mu_s. Out: a
:class:`~pipeline.gait.sway.StepOptimum` whose cost is the LP optimum t*(offset).

Gradient (envelope theorem): with the LP's primal x* and duals y (d objective / d b for
A_ub x <= b_ub, A_eq x = b_eq and the bounds), for every offset component
    dt*/dtheta = sum_j (y2_j - y1_j) dtau_j/dtheta|_f / tau_max,j         (torque rows)
               - y_eq,moment . sum_i (dr_i/dtheta x f_i)                  (moment balance)
               + (y_lo + y_hi)_{f_z,i} df_z,i/dtheta                      (pinned f_z)
where y1, y2 are the duals of the "+" and "-" torque rows and dtau|_f = dtau_g - dJ^T f at fixed
forces, all from :meth:`StepProblem.evaluate`.

Optimiser (``method``): the LP optimum is only piecewise smooth in the offset (a max of torque
ratios whose active rows change), so by default the thesis' epigraph in (t, f, offset) (§6.3.3)
is solved by the trust-region sequential LP of :mod:`pipeline.gait.swayslp`, exact on the kinks:
on the 10-minute walk of ``benchmarks/bench_run.py`` (84 steps) 11 cost evaluations per step
instead of SLSQP's 53, ending (on 21 of its steps) within 0.001 point of, often below, a
tightly converged SLSQP, where the maxiter-20 SLSQP stopped up to 3 points short.
``method="slsqp"``: SLSQP on t*(offset) directly (not in epigraph form, the gradient above),
stopped after ``maxiter`` iterations or at ``ftol``; it zigzags on the kinks.
Either starts from the better of the reference pose and the zero-interaction sway optimum and
ends with the best-feasible-point rule of :func:`pipeline.gait.sway.finish_step` (never worse
than the reference, feasible); an SLP that cannot solve its subproblem and has not improved on
the reference falls back to SLSQP (restarts optional, default none: each LP-cost evaluation
costs an LP solve).
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import minimize

from pipeline.gait.lp import LPSolution, LPWorkspace, force_lp
from pipeline.gait.stepproblem import StepEval, StepProblem
from pipeline.gait.sway import (
    EvalCache,
    StepOptimum,
    feasibility,
    finish_step,
    offset_bounds,
    stalled,
)
from pipeline.gait.swayslp import slp_minimax
from pipeline.robot.kinematics import cross3

FEAS_TOL = 1e-6
SLP_MAXITER = 30
SLP_TOL = 1e-6
DEFAULT_METHOD = "slp"
"""The optimiser of :func:`optimise_step_lp` when none is named: ``"slp"`` (module docstring)
or ``"slsqp"`` (the maxiter-20 SLSQP whose per-step results it replaced)."""


def lp_at(prob: StepProblem, e: StepEval, variant: str, mu_s: float,
          workspace: LPWorkspace | None = None) -> LPSolution:
    """The LP of the step configuration ``e`` (loaded legs only)."""
    fz = e.forces[:, 2] if variant == "tangential" else None
    contacts = e.frames.contact[:prob.robot.n_legs][prob.loaded]
    return force_lp(e.tau_grav, e.jac, prob.tau_max, contacts, e.com, prob.robot.weight_n,
                    mu_s, variant, fz, workspace=workspace)


def lp_gradient(prob: StepProblem, e: StepEval, sol: LPSolution, variant: str) -> np.ndarray:
    """(D,) d objective / d offset by the envelope theorem (module docstring)."""
    c_count, n = e.tau_grav.shape
    rows = c_count * n
    y1, y2 = sol.y_ub[:rows], sol.y_ub[rows:2 * rows]
    f = sol.forces
    d_tau_f = e.d_tau_grav - np.einsum("dcij,ci->dcj", e.d_jac, f)  # (D, C, n)
    grad = np.einsum("j,dj->d", (y2 - y1), (d_tau_f / prob.tau_max[None]).reshape(len(d_tau_f), -1))
    d_r = e.d_contact - e.d_com[:, None, :]
    moment = cross3(d_r, f[None]).sum(axis=1)  # (D, 3)
    grad -= moment @ sol.y_eq[3:]
    if variant == "tangential":
        zc = 1 + 3 * np.arange(c_count) + 2
        grad += e.d_forces[:, :, 2] @ (sol.y_lo[zc] + sol.y_hi[zc])
    return grad


class _LPCost:
    """Memoised LP cost t* (the LP's max torque ratio) at a StepEval: the last evaluation is
    kept alive with its solution and recognised by identity (never by ``id()`` of an object
    that may have been freed and its address reused)."""

    def __init__(self, prob: StepProblem, variant: str, mu_s: float) -> None:
        self.prob, self.variant, self.mu_s = prob, variant, mu_s
        self.workspace = LPWorkspace()
        self.last: StepEval | None = None
        self.sol: LPSolution | None = None

    def solution(self, e: StepEval) -> LPSolution:
        if self.last is not e or self.sol is None:
            self.last, self.sol = e, lp_at(self.prob, e, self.variant, self.mu_s,
                                           self.workspace)
        return self.sol

    def __call__(self, e: StepEval) -> float:
        sol = self.solution(e)
        return sol.t if sol.status == "optimal" else float("inf")


def optimise_step_lp(prob: StepProblem, step: int, waypoint: str, *, variant: str = "full",
                     mu_s: float = 1.0, gradient: str = "analytic", maxiter: int = 20,
                     ftol: float = 1e-6, restarts: int = 0,
                     x0: np.ndarray | None = None, method: str | None = None) -> StepOptimum:
    """Minimise the LP optimum over the body offset of one step (module docstring).

    ``x0`` (D,) is an extra starting point (e.g. the zero-interaction sway optimum): the
    optimiser starts from it if its LP optimum beats the reference pose's, else from the
    reference. Stopping rule of ``method="slp"`` (:mod:`pipeline.gait.swayslp`): the model LP
    predicts a decrease below SLP_TOL = 1e-6 (0.0001 point) or the trust region falls below
    1e-4 of the box, else SLP_MAXITER subproblems; ``maxiter`` and ``ftol`` are SLSQP's."""
    t0 = time.perf_counter()
    lp_cost = _LPCost(prob, variant, mu_s)
    cache = EvalCache(prob, lp_cost)
    d = prob.n_dof
    ref = cache.get(np.zeros(d))
    cost_ref = lp_cost(ref)

    def fun(x: np.ndarray) -> float:
        sol = lp_cost.solution(cache.get(x))
        return sol.objective if sol.status == "optimal" else 1e3

    def jac(x: np.ndarray) -> np.ndarray:
        e = cache.get(x)
        sol = lp_cost.solution(e)
        return lp_gradient(prob, e, sol, variant) if sol.status == "optimal" else np.zeros(d)

    def cons(x: np.ndarray) -> np.ndarray:
        e = cache.get(x)
        return np.concatenate([e.limits, e.reach, e.ssm])

    def cons_jac(x: np.ndarray) -> np.ndarray:
        e = cache.get(x)
        return np.vstack([e.d_limits, e.d_reach, e.d_ssm])

    constraint: dict[str, object] = {"type": "ineq", "fun": cons}
    if gradient == "analytic":
        constraint["jac"] = cons_jac
    start = np.zeros(d)
    if x0 is not None and np.any(x0 != 0):
        e0 = cache.get(np.asarray(x0, float))
        if feasibility(e0) >= -FEAS_TOL and lp_cost(e0) < cost_ref:
            start = np.asarray(x0, float)
    nit, success, message, scale = 0, False, "", 1.0
    if (method or DEFAULT_METHOD) == "slp":
        box = np.array([hi for _, hi in offset_bounds(prob)])
        res_slp, theta, e = slp_minimax(
            prob, cache.get, lp_cost.solution, lambda ev: feasibility(ev) >= -FEAS_TOL,
            variant, mu_s, start, box, maxiter=SLP_MAXITER, tol=SLP_TOL)
        cache.keep(theta, e)
        nit, success, message = res_slp.nit, res_slp.converged, res_slp.message
        if success or not stalled(cache, cost_ref):
            return finish_step(prob, step, waypoint, cache, cost_ref, success, message, nit, t0,
                               solver="SLP")
    for _ in range(restarts + 1):
        res = minimize(fun, start, jac=jac if gradient == "analytic" else None,
                       method="SLSQP", bounds=offset_bounds(prob, scale), constraints=[constraint],
                       options={"maxiter": maxiter, "ftol": ftol})
        nit += int(res.nit)
        message = str(res.message)
        feasible = feasibility(cache.get(res.x)) >= -FEAS_TOL
        success = bool(res.success) and feasible
        if success or not stalled(cache, cost_ref):
            break  # converged, or improved (the LP optimum is only piecewise smooth)
        scale *= 0.5
    return finish_step(prob, step, waypoint, cache, cost_ref, success, message, nit, t0)

