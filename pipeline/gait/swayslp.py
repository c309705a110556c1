"""Sequential LP for the sway + LP step problem: the minimax over the body offset and the
contact forces solved exactly on its kinks (thesis §6.3.3, §6.4.3-6.4.4).

In: a :class:`~pipeline.gait.stepproblem.StepProblem`, the LP variant (``"tangential"`` or
``"full"``), the memoised LP cost of :mod:`pipeline.gait.swaylp` and an
:class:`~pipeline.gait.sway.EvalCache` (the best feasible point seen), a feasible start offset
theta_0 (D,) (m, rad). Out: :class:`SLPResult` (converged or not, why, iterations); the offset
itself is the cache's best feasible point (:func:`pipeline.gait.sway.finish_step`).

The sway + LP cost t*(theta) = min over the forces f of max_j |tau_j(theta, f)| / tau_max,j
(the LP of :mod:`pipeline.gait.lp`, eqs. 6.15-6.22) is only piecewise smooth in theta (a max of
torque ratios whose active rows change), so a quasi-Newton SQP on it zigzags on the kinks. Here
the thesis' epigraph (§6.3.3: minimise t over (theta, f, t)) is linearised in theta about the
iterate theta_k, keeping f exact: with the LP's forces f_k at theta_k,
    +-(tau_j(theta_k, f) + dtau_j|_f_k . dtheta) / tau_max,j <= t      (torque rows, 6.5-6.6)
    G(theta_k) f + M dtheta = [0, 0, W, 0, 0, 0],  M = sum_i (dr_i - dc) x f_k,i   (balance)
    f_z,i = f_z,i(theta_k) + df_z,i . dtheta                     (``tangential``: pinned f_z)
    friction pyramid and effort rows unchanged (6.8-6.14, 6.17-6.22)
    g(theta_k) + dg . dtheta >= kappa r^2   (joint limits, knee reach, SSM of the problem)
    |dtheta_i| <= r box_i (trust region), theta_k + dtheta inside the offset box,
which is one LP in (t, f, s, dtheta) (the same objective t + eps * effort, eq. 6.15). Its
optimum is the first-order model of the true minimax, exact on every kink, so the iteration
converges in a few steps where the max is piecewise linear. The step is accepted if the
evaluated pose is feasible and achieves at least ACCEPT of the predicted decrease (then r
doubles when the step reached it and the model was good). A trial pose that breaks a
constraint its linearisation kept (the knee reach is strongly curved) records that constraint's
curvature kappa (its linearisation error per unit r^2) and the subproblem is solved again with
the margin kappa r^2, which vanishes as r does; otherwise a rejected step shrinks r to SHRINK
times its length. A model decrease below ``tol`` while margins may block the step shrinks r.

Stopping rule: converged when the model predicts a decrease below ``tol`` (default 1e-6,
0.0001 point of the cost: a first-order stationary point of the minimax to that tolerance) or
the trust region is below RHO_MIN of the box; else stopped after ``maxiter`` subproblems (the
best feasible point evaluated is kept either way, so the result is never worse than the
start). A subproblem LP that HiGHS cannot solve ends the iteration unconverged (the caller
falls back to SLSQP if nothing was gained).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pipeline.gait.lp import LPModel, LPSolution, LPWorkspace, build_lp
from pipeline.gait.stepproblem import StepEval, StepProblem
from pipeline.robot.kinematics import cross3

ACCEPT = 0.1
"""A step is accepted when the true decrease is at least this share of the model's."""
SHRINK = 0.25
"""The trust region's factor after a rejected step."""
RHO_START = 0.25
"""The initial trust region, a share of the offset box (0.1 m, 0.0875 rad); on a LONG10 sample
of 21 steps 0.1 took 11 % more evaluations, 0.5 ended up to 0.036 point short."""
RHO_MIN = 1e-4
"""Converged when the trust region is below this share of the box (40 um, 35 urad)."""


@dataclass(frozen=True)
class SLPResult:
    """Outcome of :func:`slp_minimax`: ``converged`` by the stopping rule (module docstring),
    ``message`` why it stopped, ``nit`` subproblems solved."""

    converged: bool
    message: str
    nit: int


def subproblem(prob: StepProblem, e: StepEval, sol: LPSolution, variant: str, mu_s: float,
               lo: np.ndarray, hi: np.ndarray, margin: np.ndarray) -> LPModel:
    """The linearised epigraph LP about the evaluation ``e`` with LP solution ``sol`` (module
    docstring); variables (t, f (3C), s (3C), dtheta (D)), dtheta in [lo, hi] (D,); each
    linearised constraint is kept ``margin`` (G,) inside its bound."""
    c_count, n = e.tau_grav.shape
    contacts = e.frames.contact[:prob.robot.n_legs][prob.loaded]
    fz = e.forces[:, 2] if variant == "tangential" else None
    base = build_lp(e.tau_grav, e.jac, prob.tau_max, contacts, e.com, prob.robot.weight_n,
                    mu_s, variant, fz)
    d = len(lo)
    rows = c_count * n
    f = sol.forces
    d_tau = ((e.d_tau_grav - np.einsum("dcij,ci->dcj", e.d_jac, f))
             / prob.tau_max[None]).reshape(d, rows).T  # (rows, D)
    g = np.concatenate([e.limits, e.reach, e.ssm])
    dg = np.vstack([e.d_limits, e.d_reach, e.d_ssm])  # (G, D)
    a_ub = np.block([[base.a_ub, np.vstack([d_tau, -d_tau,
                                            np.zeros((len(base.b_ub) - 2 * rows, d))])],
                     [np.zeros((len(g), base.a_ub.shape[1])), -dg]])
    b_ub = np.concatenate([base.b_ub, g - margin])
    moment = cross3(e.d_contact - e.d_com[:, None, :], f[None]).sum(axis=1)  # (D, 3)
    a_eq = np.hstack([base.a_eq, np.vstack([np.zeros((3, d)), moment.T])])
    b_eq = base.b_eq
    bounds = np.vstack([base.bounds, np.stack([lo, hi], axis=1)])
    if variant == "tangential":  # f_z follows the zero-interaction normal forces
        zc = 1 + 3 * np.arange(c_count) + 2
        pin = np.zeros((c_count, a_eq.shape[1]))
        pin[np.arange(c_count), zc] = 1.0
        pin[:, -d:] = -e.d_forces[:, :, 2].T
        a_eq = np.vstack([a_eq, pin])
        b_eq = np.concatenate([b_eq, e.forces[:, 2]])
        bounds[zc, 0], bounds[zc, 1] = 0.0, np.inf
    c = np.concatenate([base.c, np.zeros(d)])
    return LPModel(c=c, a_ub=a_ub, b_ub=b_ub, a_eq=a_eq, b_eq=b_eq, bounds=bounds,
                   n_torque_rows=base.n_torque_rows)


def slp_minimax(prob: StepProblem, get: Callable[[np.ndarray], StepEval],
                solution: Callable[[StepEval], LPSolution], feasible: Callable[[StepEval], bool],
                variant: str, mu_s: float, start: np.ndarray, box: np.ndarray, *,
                maxiter: int = 30, tol: float = 1e-6) -> tuple[SLPResult, np.ndarray, StepEval]:
    """Trust-region sequential LP from the feasible ``start`` (D,) inside ``box`` (D,) (the
    offset bounds +-box); ``get`` evaluates an offset, ``solution`` its LP. Returns the result,
    the last accepted offset and its evaluation (module docstring)."""
    theta = np.asarray(start, float)
    e = get(theta)
    sol = solution(e)
    if sol.status != "optimal":
        return SLPResult(False, f"LP at the start: {sol.reason}", 0), theta, e
    r = RHO_START
    workspace = LPWorkspace()
    d = len(theta)
    kappa: np.ndarray | None = None  # (G,) constraint curvature seen, per unit radius^2
    for it in range(1, maxiter + 1):
        rho = r * box
        lo, hi = np.maximum(-rho, -box - theta), np.minimum(rho, box - theta)
        g = np.concatenate([e.limits, e.reach, e.ssm])
        dg = np.vstack([e.d_limits, e.d_reach, e.d_ssm])
        margin = np.zeros(len(g)) if kappa is None else kappa * r * r
        sub = workspace.solve(subproblem(prob, e, sol, variant, mu_s, lo, hi, margin),
                              e.tau_grav, e.jac, prob.tau_max)
        if sub.status != "optimal" and np.any(margin > 0):  # margins the start cannot keep
            margin = np.minimum(margin, np.maximum(g, 0.0))
            sub = workspace.solve(subproblem(prob, e, sol, variant, mu_s, lo, hi, margin),
                                  e.tau_grav, e.jac, prob.tau_max)
        if sub.status != "optimal":
            return SLPResult(False, f"subproblem: {sub.reason}", it), theta, e
        step = sub.x[-d:]
        predicted = sol.objective - sub.objective
        if predicted < tol:
            if kappa is None or not np.any(margin > tol):
                return SLPResult(True, "model decrease below tolerance", it), theta, e
            r *= SHRINK  # the curvature margins may block the step: smaller ones
            continue
        cand = theta + step
        e_new = get(cand)
        sol_new = solution(e_new)
        ok = sol_new.status == "optimal" and feasible(e_new)
        actual = sol.objective - sol_new.objective if ok else -np.inf
        r_step = float(np.max(np.abs(step) / box))
        if actual >= ACCEPT * predicted:
            if actual >= 0.75 * predicted and r_step >= 0.999 * r:
                r = min(2.0 * r, 1.0)
            theta, e, sol = cand, e_new, sol_new
            continue
        g_new = np.concatenate([e_new.limits, e_new.reach, e_new.ssm])
        err = np.maximum(g + dg @ step - g_new, 0.0) / max(r_step, 1e-12) ** 2
        violated = g_new < 0.0
        if violated.any() and np.any(err[violated] > (0 if kappa is None else kappa[violated])):
            kappa = err if kappa is None else np.maximum(kappa, err)  # retry, curvature known
        else:
            r = SHRINK * r_step
        if r < RHO_MIN:
            return SLPResult(True, "trust region below tolerance", it), theta, e
    return SLPResult(False, f"maxiter {maxiter} reached", maxiter), theta, e
