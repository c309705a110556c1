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

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from scipy.optimize import linprog

from pipeline.gait.lplayout import (
    EPSILON_PER_N,
    LPArrays,
    check_lp_options,
    constant_rows,
    pose_arrays,
    row_major_rank,
)
from pipeline.gait.zistatics import grasp

__all__ = ["EPSILON_PER_N", "IncrementalLPWorkspace", "LPModel", "LPSolution", "LPWorkspace",
           "balanced_normal_forces", "build_lp", "force_lp", "solve_lp"]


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
    """Assemble the LP of the module docstring (dense matrices)."""
    c_count, n = tau_grav.shape
    check_lp_options(variant, mu_s, fz_fixed, c_count)
    nv = 1 + 6 * c_count
    fo, so = 1, 1 + 3 * c_count
    # torque rows: +-(tau_g - J^T f)/tau_max - t <= 0
    jt = jac.transpose(0, 2, 1) / tau_max[..., None]  # (C, n, 3)
    rows = c_count * n
    blocks = np.zeros((c_count, n, c_count, 3))
    blocks[np.arange(c_count), :, np.arange(c_count), :] = jt  # block diagonal
    a_tau = blocks.reshape(rows, 3 * c_count)
    g = (tau_grav / tau_max).ravel()
    fixed = constant_rows(c_count, float(mu_s))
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
        assert fz_fixed is not None
        bounds[zc, 0] = fz_fixed
        bounds[zc, 1] = fz_fixed
    c = np.zeros(nv)
    c[0] = 1.0
    c[so:] = eps
    return LPModel(c=c, a_ub=a_ub, b_ub=b_ub, a_eq=a_eq, b_eq=b_eq, bounds=bounds,
                   n_torque_rows=2 * rows)


def solve_lp(model: LPModel, tau_grav: np.ndarray, jac: np.ndarray, tau_max: np.ndarray,
             method: str = "highs") -> LPSolution:
    """Solve ``model`` with HiGHS (``method`` any of SciPy's HiGHS methods)."""
    res = linprog(model.c, A_ub=model.a_ub, b_ub=model.b_ub, A_eq=model.a_eq, b_eq=model.b_eq,
                  bounds=[(lo if np.isfinite(lo) else None, hi if np.isfinite(hi) else None)
                          for lo, hi in model.bounds], method=method)
    if res.status != 0 or res.x is None:
        why = {2: "infeasible (friction or no-pull constraints cannot balance the weight)",
               3: "unbounded", 4: "numerical difficulties"}.get(res.status, str(res.message))
        return _infeasible(tau_grav.shape, f"HiGHS: {why}")
    return _optimal(tau_grav, jac, tau_max, res.x, float(res.fun),
                    np.asarray(res.ineqlin.marginals), np.asarray(res.eqlin.marginals),
                    np.asarray(res.lower.marginals), np.asarray(res.upper.marginals))


def _infeasible(shape: tuple[int, int], reason: str) -> LPSolution:
    c_count, n = shape
    return LPSolution(status="infeasible", reason=reason, t=float("nan"),
                      objective=float("nan"), forces=np.full((c_count, 3), np.nan),
                      tau=np.full((c_count, n), np.nan), mu_needed=np.full(c_count, np.nan),
                      x=np.zeros(0), y_ub=np.zeros(0), y_eq=np.zeros(0), y_lo=np.zeros(0),
                      y_hi=np.zeros(0))


def _optimal(tau_grav: np.ndarray, jac: np.ndarray, tau_max: np.ndarray, x: np.ndarray,
             objective: float, y_ub: np.ndarray, y_eq: np.ndarray, y_lo: np.ndarray,
             y_hi: np.ndarray) -> LPSolution:
    """The solution of primal ``x`` (1 + 6C,): forces, torques, t, mu_needed."""
    c_count = len(tau_grav)
    f = x[1:1 + 3 * c_count].reshape(c_count, 3)
    tau = tau_grav - (f[:, None, :] @ jac)[:, 0]  # tau_g - J^T f per foot
    mu = np.full(c_count, np.nan)
    np.divide(np.hypot(f[:, 0], f[:, 1]), f[:, 2], out=mu, where=f[:, 2] > 1e-9)
    return LPSolution(status="optimal", reason="", t=float(np.abs(tau / tau_max).max()),
                      objective=objective, forces=f, tau=tau, mu_needed=mu, x=x, y_ub=y_ub,
                      y_eq=y_eq, y_lo=y_lo, y_hi=y_hi)


def force_lp(tau_grav: np.ndarray, jac: np.ndarray, tau_max: np.ndarray, contacts: np.ndarray,
             com: np.ndarray, weight_n: float, mu_s: float = 1.0, variant: str = "full",
             fz_fixed: np.ndarray | None = None, method: str = "highs",
             workspace: LPWorkspace | None = None) -> LPSolution:
    """Build and solve the LP of one pose (see the module docstring) with
    :func:`scipy.optimize.linprog`, or with a ``workspace`` in its persistent HiGHS model
    (:meth:`LPWorkspace.solve_pose`, no dense matrices built; ``method`` is then unused)."""
    if workspace is not None:
        return workspace.solve_pose(tau_grav, jac, tau_max, contacts, com, weight_n, mu_s,
                                    variant, fz_fixed)
    model = build_lp(tau_grav, jac, tau_max, contacts, com, weight_n, mu_s, variant, fz_fixed)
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


def _model_arrays(model: LPModel) -> LPArrays:
    from scipy.sparse import csc_matrix

    a = csc_matrix(np.vstack([model.a_ub, model.a_eq]))
    n_ub = len(model.b_ub)
    rows, cols = a.indices.astype(np.int32), np.repeat(np.arange(a.shape[1]), np.diff(a.indptr))
    return LPArrays(start=a.indptr.astype(np.int32), index=rows, value=a.data, col_of=cols,
                   row_major=row_major_rank(rows, cols), cost=model.c,
                   col_lower=np.ascontiguousarray(model.bounds[:, 0]),
                   col_upper=np.ascontiguousarray(model.bounds[:, 1]),
                   row_lower=np.concatenate([np.full(n_ub, -np.inf), model.b_eq]),
                   row_upper=np.concatenate([model.b_ub, model.b_eq]), n_ub=n_ub,
                   pinned=int(np.count_nonzero(model.bounds[:, 0] == model.bounds[:, 1])))


class LPWorkspace:
    """One HiGHS model reused across poses. Each solve passes the pose's whole LP in one call
    (``passModel`` with the column-wise arrays of :mod:`pipeline.gait.lplayout`: a template
    with the pose-dependent entries scattered in) and restarts the dual simplex from the
    last optimal basis of the same shape (rows, columns, pinned columns) (``setBasis``; a few
    iterations between the nearby poses of an SQP). Same LP, same
    optimum as :func:`solve_lp` on :func:`build_lp` (``tests/gait/test_gait_lp.py``); 2.4x
    faster per solve than the previous workspace, 1.4-1.9x than
    :class:`IncrementalLPWorkspace` (``benchmarks/bench_lp.py``).
    After an infeasible pose the next one of its shape starts cold.

    Where the optimum is degenerate (several optimal vertices or duals, e.g. the tangential
    LP's pinned f_z and its x, y moment rows) the vertex and duals it ends at may differ from
    :class:`IncrementalLPWorkspace`'s (the simplex starts from the same basis, with other
    pricing weights), and an SQP on the LP optimum may then take another path.

    Duals: y_ub, y_eq are HiGHS' row duals (d objective / d b_ub, b_eq, as in
    :func:`solve_lp`); the column duals are split by sign into y_lo >= 0 (d objective / d
    lower bound, a column at its lower bound) and y_hi <= 0 (upper bound), so for a pinned
    column (the tangential f_z) y_lo + y_hi is d objective / d pinned value."""

    options: ClassVar[tuple[tuple[str, int], ...]] = (("simplex_dual_edge_weight_strategy", 1),)
    """HiGHS options: Devex pricing -- from a warm-start basis HiGHS' default (dual steepest
    edge) first computes the exact edge weights, one solve per row, which is a fifth of a
    solve of these small LPs; the optima agree to 1e-11 on the SQP poses of
    ``benchmarks/bench_lp.py``."""

    def __init__(self) -> None:
        import highspy

        self._hs = highspy
        self._h: object | None = None
        self._bases: dict[tuple[int, int, int], object] = {}
        """The last optimal basis of each shape (a plan's moves alternate 5 and 6 feet)."""

    def _new_highs(self) -> object:
        h = _quiet_highs(self._hs)
        for name, value in self.options:
            h.setOptionValue(name, value)  # type: ignore[attr-defined]
        return h

    def solve(self, model: LPModel, tau_grav: np.ndarray, jac: np.ndarray,
              tau_max: np.ndarray) -> LPSolution:
        """Solve ``model`` (built by :func:`build_lp`), warm-started when the shape repeats."""
        return self._solve(_model_arrays(model), tau_grav, jac, tau_max)

    def solve_pose(self, tau_grav: np.ndarray, jac: np.ndarray, tau_max: np.ndarray,
                   contacts: np.ndarray, com: np.ndarray, weight_n: float, mu_s: float = 1.0,
                   variant: str = "full", fz_fixed: np.ndarray | None = None) -> LPSolution:
        """The LP of one pose (arguments of :func:`force_lp`), warm-started when the shape
        repeats; raises OptimisationError for the bad options :func:`build_lp` rejects."""
        return self._solve(pose_arrays(tau_grav, jac, tau_max, contacts, com, weight_n, mu_s,
                                        variant, fz_fixed), tau_grav, jac, tau_max)

    def _pass(self, h: object, lp: LPArrays, keep: np.ndarray | None = None) -> bool:
        """Load ``lp`` into ``h`` (only the entries ``keep`` if given); False if HiGHS
        rejects its data."""
        start, index, value = lp.start, lp.index, lp.value
        if keep is not None:
            start = np.searchsorted(np.flatnonzero(keep), start).astype(np.int32)
            index, value = index[keep], value[keep]
        passed = h.passModel(  # type: ignore[attr-defined]
            len(lp.cost), len(lp.row_lower), len(value), 1, 1, 0.0, lp.cost, lp.col_lower,
            lp.col_upper, lp.row_lower, lp.row_upper, start, index, value,
            np.zeros(len(lp.cost), np.int32))  # column-wise, minimise, continuous
        return bool(passed != self._hs.HighsStatus.kError)

    def _solve(self, lp: LPArrays, tau_grav: np.ndarray, jac: np.ndarray,
               tau_max: np.ndarray) -> LPSolution:
        """Pass the LP, warm-start, run, unpack."""
        if self._h is None:
            self._h = self._new_highs()
        h = self._h
        if not self._pass(h, lp):
            self._bases.pop(lp.key, None)
            return _infeasible(tau_grav.shape, "HiGHS: the LP's data are not finite")
        if lp.key in self._bases:
            h.setBasis(self._bases[lp.key])  # type: ignore[attr-defined]
        sol = self._run(h, lp, tau_grav, jac, tau_max)
        if sol.status == "optimal":
            self._bases[lp.key] = h.getBasis()  # type: ignore[attr-defined]
        else:
            self._bases.pop(lp.key, None)
        return sol

    def _run(self, h: object, lp: LPArrays, tau_grav: np.ndarray, jac: np.ndarray,
             tau_max: np.ndarray) -> LPSolution:
        h.run()  # type: ignore[attr-defined]
        status = h.getModelStatus()  # type: ignore[attr-defined]
        if status != self._hs.HighsModelStatus.kOptimal:
            why = h.modelStatusToString(status)  # type: ignore[attr-defined]
            return _infeasible(tau_grav.shape, f"HiGHS: {why}")
        sol = h.getSolution()  # type: ignore[attr-defined]
        x = np.asarray(sol.col_value)
        row_dual = np.asarray(sol.row_dual)
        col_dual = np.asarray(sol.col_dual)
        return _optimal(tau_grav, jac, tau_max, x, float(lp.cost @ x), row_dual[:lp.n_ub],
                        row_dual[lp.n_ub:], np.maximum(col_dual, 0.0),
                        np.minimum(col_dual, 0.0))


class IncrementalLPWorkspace(LPWorkspace):
    """The persistent HiGHS model updated in place: the first pose of a shape (or of a new
    sparsity, e.g. mu_s changed to 0) is passed whole, its exact zeros left out, then each pose
    changes the matrix entries that differ
    from the previous pose's, one ``changeCoeff`` call each in row-major order, and every
    row and column bound; the dual simplex goes on from HiGHS' state of the previous solve.
    The same HiGHS calls as the workspace this package had before :class:`LPWorkspace`
    (which built dense matrices and compared them whole), so the same vertices and duals
    bit for bit; 1.25-1.75x faster than that one (``benchmarks/bench_lp.py``). After an
    infeasible pose the model is built anew."""

    options: ClassVar[tuple[tuple[str, int], ...]] = ()
    """HiGHS' defaults, as the previous workspace."""

    def __init__(self) -> None:
        super().__init__()
        self._last: LPArrays | None = None
        self._key: tuple[int, int, int] | None = None

    def _solve(self, lp: LPArrays, tau_grav: np.ndarray, jac: np.ndarray,
               tau_max: np.ndarray) -> LPSolution:
        last, h = self._last, self._h
        same = (h is not None and last is not None and lp.key == self._key
                and np.array_equal(lp.start, last.start) and np.array_equal(lp.index, last.index))
        if not same or h is None or last is None:
            h = self._new_highs()
            if not self._pass(h, lp, lp.value != 0):
                self._h = self._last = None
                return _infeasible(tau_grav.shape, "HiGHS: the LP's data are not finite")
            self._h, self._key = h, lp.key
        else:
            changed = np.flatnonzero(lp.value != last.value)
            changed = changed[np.argsort(lp.row_major[changed])]
            for r, c, v in zip(lp.index[changed].tolist(), lp.col_of[changed].tolist(),
                               lp.value[changed].tolist(), strict=True):
                h.changeCoeff(r, c, v)  # type: ignore[attr-defined]
            n_row, n_col = len(lp.row_lower), len(lp.cost)
            h.changeRowsBounds(n_row, np.arange(n_row, dtype=np.int32),  # type: ignore[attr-defined]
                               lp.row_lower, lp.row_upper)
            h.changeColsBounds(n_col, np.arange(n_col, dtype=np.int32),  # type: ignore[attr-defined]
                               lp.col_lower, lp.col_upper)
        self._last = lp
        sol = self._run(h, lp, tau_grav, jac, tau_max)
        if sol.status != "optimal":
            self._h = self._last = None
        return sol
