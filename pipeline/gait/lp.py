"""The contact-force null-space LP of one pose (thesis ch. 6, eqs. 6.3-6.22), solved by HiGHS.

In: for the C loaded feet of a pose: gravity torques tau_g (C, n) N m, contact Jacobians
J (C, 3, n) m/rad, torque limits (C, n) N m, contact points (C, 3) m and the CoM (3,) m in {W},
the weight W (N), the static friction coefficient mu_s and the variant: ``"full"`` (all force
components free) or ``"tangential"`` (normal forces pinned to ``fz_fixed`` (C,) N, e.g. the
zero-interaction or spring solution). Out: :class:`LPSolution` -- forces (C, 3) N (ground on
robot), torques, the optimum t = max torque ratio, the friction each foot needs and the duals
(for the sway + LP gradient).

LP (variables X = {t, f_1..f_C, s_1..s_C}, eq. 6.16):
    minimise  t + eps * sum_i (s_xi + s_yi + s_zi)                             (eq. 6.15)
    s.t.      +-(tau_g,j - J_j^T f) / tau_max,j <= t   for every loaded joint  (eqs. 6.5-6.6)
              G f = [0, 0, W, 0, 0, 0]  (force and moment balance about the CoM, eq. 2.28)
              +-f_x,i <= mu_c f_z,i,  +-f_y,i <= mu_c f_z,i,  mu_c = mu_s / sqrt(2)  (6.8-6.14)
              f_z,i >= 0 (no pulling)
              +-f_k,i <= s_k,i                                                  (6.17-6.22)
Signs: f is the ground's force on the robot (f_z > 0 pushes up), tau = tau_g - J^T f; the
thesis writes the robot's force on the ground (f_z <= 0), so its eqs. 6.11-6.14 read the same
after f -> -f. The bound t <= 1 (eq. 6.5) is not imposed: a saturating pose gets its best
forces and reports t > 1 instead of "infeasible". ``eps`` = 1e-7 per N keeps the effort term
below 1e-3 of t. An infeasible LP (e.g. pinned normal forces that need more friction than mu_s
allows) returns ``status="infeasible"`` with HiGHS' reason; nothing is raised.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from pipeline.gait.errors import OptimisationError
from pipeline.gait.zistatics import grasp

EPSILON_PER_N = 1e-7


@dataclass(frozen=True)
class LPSolution:
    """One pose's LP result. forces (C, 3) N; tau (C, n) N m; t: max |tau/tau_max| over the
    loaded joints (the cost, eq. 6.2); objective: t + eps * effort; mu_needed (C,) =
    |f_t| / f_z per foot (eq. 6.7; NaN where f_z = 0); status "optimal" or "infeasible";
    x, y_ub, y_eq, y_lo, y_hi: primal and duals (d objective / d b_ub, b_eq, bounds)."""

    status: str
    reason: str
    t: float
    objective: float
    forces: np.ndarray
    tau: np.ndarray
    mu_needed: np.ndarray
    x: np.ndarray
    y_ub: np.ndarray
    y_eq: np.ndarray
    y_lo: np.ndarray
    y_hi: np.ndarray


@dataclass(frozen=True)
class LPModel:
    """The matrices of the LP (variables: t, f (3C), s (3C))."""

    c: np.ndarray
    a_ub: np.ndarray
    b_ub: np.ndarray
    a_eq: np.ndarray
    b_eq: np.ndarray
    bounds: np.ndarray
    n_torque_rows: int


def balanced_normal_forces(contacts: np.ndarray, com: np.ndarray, weight_n: float,
                           forces: np.ndarray) -> np.ndarray:
    """Normal forces (C,) N to pin in the tangential LP: those of ``forces`` (C, 3) N (e.g. a
    spring-mass solution, balanced to its solver's tolerance, ~1e-9 of the weight) with the
    least-norm correction that makes the three balance rows they enter -- sum f_z = W and the
    x and y moments about ``com`` (3,) of contacts (C, 3), given the tangential forces of
    ``forces`` -- hold to rounding. Without it a residual of a few 1e-5 N exceeds HiGHS'
    feasibility tolerance (1e-7) and the LP, whose tangential forces cannot produce x/y
    moments on flat ground, is reported infeasible."""
    g = grasp(contacts, com)
    res = g @ forces.ravel() - np.array([0.0, 0.0, weight_n, 0.0, 0.0, 0.0])
    zc = 3 * np.arange(len(contacts)) + 2
    a = g[2:5][:, zc]  # (3, C): d rows / d f_z
    return forces[:, 2] - np.linalg.lstsq(a, res[2:5], rcond=None)[0]


def build_lp(tau_grav: np.ndarray, jac: np.ndarray, tau_max: np.ndarray, contacts: np.ndarray,
             com: np.ndarray, weight_n: float, mu_s: float, variant: str = "full",
             fz_fixed: np.ndarray | None = None, eps: float = EPSILON_PER_N) -> LPModel:
    """Assemble the LP of the module docstring."""
    if variant not in ("full", "tangential"):
        raise OptimisationError(f"LP variant must be 'full' or 'tangential', got {variant!r}")
    if not np.isfinite(mu_s) or mu_s < 0:
        raise OptimisationError(f"friction coefficient mu_s must be >= 0, got {mu_s!r}")
    c_count, n = tau_grav.shape
    nv = 1 + 6 * c_count
    fo, so = 1, 1 + 3 * c_count
    # torque rows: +-(tau_g - J^T f)/tau_max - t <= 0
    jt = jac.transpose(0, 2, 1) / tau_max[..., None]  # (C, n, 3)
    rows = c_count * n
    blocks = np.zeros((c_count, n, c_count, 3))
    blocks[np.arange(c_count), :, np.arange(c_count), :] = jt  # block diagonal
    a_tau = blocks.reshape(rows, 3 * c_count)
    g = (tau_grav / tau_max).ravel()
    fixed = _constant_rows(c_count, float(mu_s))
    a_ub = np.zeros((2 * rows + len(fixed), nv))
    a_ub[:2 * rows, 0] = -1.0
    a_ub[:rows, fo:so] = -a_tau
    a_ub[rows:2 * rows, fo:so] = a_tau
    a_ub[2 * rows:] = fixed
    b_ub = np.concatenate([-g, g, np.zeros(len(fixed))])
    a_eq = np.zeros((6, nv))
    a_eq[:, fo:so] = grasp(contacts, com)
    b_eq = np.array([0.0, 0.0, weight_n, 0.0, 0.0, 0.0])
    bounds = np.zeros((nv, 2))
    bounds[:, 0], bounds[:, 1] = -np.inf, np.inf
    bounds[0, 0] = 0.0
    bounds[so:, 0] = 0.0
    zc = fo + 3 * np.arange(c_count) + 2
    bounds[zc, 0] = 0.0
    if variant == "tangential":
        if fz_fixed is None or fz_fixed.shape != (c_count,):
            raise OptimisationError("the tangential LP needs the normal forces fz_fixed (C,)")
        bounds[zc, 0] = fz_fixed
        bounds[zc, 1] = fz_fixed
    c = np.zeros(nv)
    c[0] = 1.0
    c[so:] = eps
    return LPModel(c=c, a_ub=a_ub, b_ub=b_ub, a_eq=a_eq, b_eq=b_eq, bounds=bounds,
                   n_torque_rows=2 * rows)


@functools.lru_cache(maxsize=32)
def _constant_rows(c_count: int, mu_s: float) -> np.ndarray:
    """The rows of the LP that do not depend on the pose (read-only, (10 C, 1 + 6 C)): per
    foot the friction pyramid +-f_x, +-f_y <= mu_c f_z (4 rows), then +-f_k <= s_k (6)."""
    nv = 1 + 6 * c_count
    fo, so = 1, 1 + 3 * c_count
    mu_c = mu_s / np.sqrt(2.0)
    fr = np.zeros((4 * c_count, nv))
    ef = np.zeros((6 * c_count, nv))
    for i in range(c_count):
        x, y, z = fo + 3 * i, fo + 3 * i + 1, fo + 3 * i + 2
        for r, (col, sign) in enumerate(((x, 1.0), (x, -1.0), (y, 1.0), (y, -1.0))):
            fr[4 * i + r, col] = sign
            fr[4 * i + r, z] = -mu_c
        for k in range(3):
            for r, sgn in enumerate((1.0, -1.0)):
                ef[6 * i + 2 * k + r, fo + 3 * i + k] = sgn
                ef[6 * i + 2 * k + r, so + 3 * i + k] = -1.0
    out = np.vstack([fr, ef])
    out.flags.writeable = False
    return out


def solve_lp(model: LPModel, tau_grav: np.ndarray, jac: np.ndarray, tau_max: np.ndarray,
             method: str = "highs") -> LPSolution:
    """Solve ``model`` with HiGHS (``method`` any of SciPy's HiGHS methods)."""
    c_count, n = tau_grav.shape
    res = linprog(model.c, A_ub=model.a_ub, b_ub=model.b_ub, A_eq=model.a_eq, b_eq=model.b_eq,
                  bounds=[(lo if np.isfinite(lo) else None, hi if np.isfinite(hi) else None)
                          for lo, hi in model.bounds], method=method)
    nan = np.full((c_count, 3), np.nan)
    if res.status != 0 or res.x is None:
        why = {2: "infeasible (friction or no-pull constraints cannot balance the weight)",
               3: "unbounded", 4: "numerical difficulties"}.get(res.status, str(res.message))
        return LPSolution(status="infeasible", reason=f"HiGHS: {why}", t=float("nan"),
                          objective=float("nan"), forces=nan, tau=np.full((c_count, n), np.nan),
                          mu_needed=np.full(c_count, np.nan), x=np.zeros(0), y_ub=np.zeros(0),
                          y_eq=np.zeros(0), y_lo=np.zeros(0), y_hi=np.zeros(0))
    f = res.x[1:1 + 3 * c_count].reshape(c_count, 3)
    tau = tau_grav - np.einsum("cij,ci->cj", jac, f)
    with np.errstate(divide="ignore", invalid="ignore"):
        mu = np.where(f[:, 2] > 1e-9, np.hypot(f[:, 0], f[:, 1]) / f[:, 2], np.nan)
    return LPSolution(status="optimal", reason="", t=float(np.abs(tau / tau_max).max()),
                      objective=float(res.fun), forces=f, tau=tau, mu_needed=mu, x=res.x,
                      y_ub=np.asarray(res.ineqlin.marginals), y_eq=np.asarray(res.eqlin.marginals),
                      y_lo=np.asarray(res.lower.marginals), y_hi=np.asarray(res.upper.marginals))


def force_lp(tau_grav: np.ndarray, jac: np.ndarray, tau_max: np.ndarray, contacts: np.ndarray,
             com: np.ndarray, weight_n: float, mu_s: float = 1.0, variant: str = "full",
             fz_fixed: np.ndarray | None = None, method: str = "highs",
             workspace: LPWorkspace | None = None) -> LPSolution:
    """Build and solve the LP of one pose (see the module docstring); with a ``workspace``
    the persistent HiGHS model is used instead of :func:`scipy.optimize.linprog`."""
    model = build_lp(tau_grav, jac, tau_max, contacts, com, weight_n, mu_s, variant, fz_fixed)
    if workspace is not None:
        return workspace.solve(model, tau_grav, jac, tau_max)
    return solve_lp(model, tau_grav, jac, tau_max, method)


def _quiet_highs(hs: object) -> object:
    """A ``highspy.Highs`` with logging off; its constructor prints a banner straight to file
    descriptor 1, which is silenced here so stdout stays clean."""
    import os
    import sys

    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            h = hs.Highs()  # type: ignore[attr-defined]
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    h.setOptionValue("output_flag", False)
    return h


class LPWorkspace:
    """One HiGHS model kept across poses of the same shape (C loaded feet, variant): each
    solve changes only the coefficients and bounds that differ from the previous pose and
    restarts the dual simplex from the previous basis, about twice as fast as building the LP
    anew with :func:`scipy.optimize.linprog` (same optimum; ``tests/gait`` checks both)."""

    def __init__(self) -> None:
        import highspy

        self._hs = highspy
        self._h: object | None = None
        self._key: tuple[int, int, int] | None = None
        self._a: np.ndarray | None = None
        self._rows: np.ndarray | None = None
        self._cols: np.ndarray | None = None

    def solve(self, model: LPModel, tau_grav: np.ndarray, jac: np.ndarray,
              tau_max: np.ndarray) -> LPSolution:
        """Solve ``model`` (built by :func:`build_lp`), warm-started when the shape repeats."""
        hs = self._hs
        inf = hs.kHighsInf
        a = np.vstack([model.a_ub, model.a_eq])
        lo = np.concatenate([np.full(len(model.b_ub), -inf), model.b_eq])
        hi = np.concatenate([model.b_ub, model.b_eq])
        cl = np.where(np.isfinite(model.bounds[:, 0]), model.bounds[:, 0], -inf)
        cu = np.where(np.isfinite(model.bounds[:, 1]), model.bounds[:, 1], inf)
        key = (a.shape[0], a.shape[1], int(np.count_nonzero(model.bounds[:, 0] ==
                                                             model.bounds[:, 1])))
        if self._h is None or key != self._key or self._a is None:
            from scipy.sparse import csc_matrix

            h = _quiet_highs(hs)
            lp = hs.HighsLp()
            lp.num_col_, lp.num_row_ = a.shape[1], a.shape[0]
            lp.col_cost_, lp.col_lower_, lp.col_upper_ = model.c, cl, cu
            lp.row_lower_, lp.row_upper_ = lo, hi
            sp = csc_matrix(a)
            lp.a_matrix_.format_ = hs.MatrixFormat.kColwise
            lp.a_matrix_.start_, lp.a_matrix_.index_ = sp.indptr, sp.indices
            lp.a_matrix_.value_ = sp.data
            h.passModel(lp)  # type: ignore[attr-defined]
            self._h, self._key, self._a = h, key, a
        else:
            h = self._h
            rr, cc = np.nonzero(a != self._a)
            for r, c, v in zip(rr.tolist(), cc.tolist(), a[rr, cc].tolist(), strict=True):
                h.changeCoeff(r, c, v)  # type: ignore[attr-defined]
            idx = np.arange(len(lo), dtype=np.int32)
            h.changeRowsBounds(len(lo), idx, lo, hi)  # type: ignore[attr-defined]
            cidx = np.arange(len(cl), dtype=np.int32)
            h.changeColsBounds(len(cl), cidx, cl, cu)  # type: ignore[attr-defined]
            self._a = a
        h.run()  # type: ignore[attr-defined]
        status = h.getModelStatus()  # type: ignore[attr-defined]
        c_count, n = tau_grav.shape
        if status != hs.HighsModelStatus.kOptimal:
            self._h = None
            why = h.modelStatusToString(status)  # type: ignore[attr-defined]
            return LPSolution(status="infeasible", reason=f"HiGHS: {why}",
                              t=float("nan"), objective=float("nan"),
                              forces=np.full((c_count, 3), np.nan),
                              tau=np.full((c_count, n), np.nan),
                              mu_needed=np.full(c_count, np.nan), x=np.zeros(0),
                              y_ub=np.zeros(0), y_eq=np.zeros(0), y_lo=np.zeros(0),
                              y_hi=np.zeros(0))
        sol = h.getSolution()  # type: ignore[attr-defined]
        x = np.asarray(sol.col_value)
        row_dual = np.asarray(sol.row_dual)
        col_dual = np.asarray(sol.col_dual)
        n_ub = len(model.b_ub)
        f = x[1:1 + 3 * c_count].reshape(c_count, 3)
        tau = tau_grav - np.einsum("cij,ci->cj", jac, f)
        with np.errstate(divide="ignore", invalid="ignore"):
            mu = np.where(f[:, 2] > 1e-9, np.hypot(f[:, 0], f[:, 1]) / f[:, 2], np.nan)
        return LPSolution(status="optimal", reason="", t=float(np.abs(tau / tau_max).max()),
                          objective=float(model.c @ x), forces=f, tau=tau, mu_needed=mu, x=x,
                          y_ub=row_dual[:n_ub], y_eq=row_dual[n_ub:], y_lo=col_dual,
                          y_hi=np.zeros_like(col_dual))
