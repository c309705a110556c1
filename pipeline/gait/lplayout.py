"""The sparse, column-wise layout of the contact-force LP of :mod:`pipeline.gait.lp` for one
shape, and the arrays of one pose written into it (:func:`pose_arrays`; thesis ch. 6, eqs.
6.3-6.22).

In: the shape once -- C loaded feet, n joints per leg, mu_s (:func:`lp_layout`, cached); then
per pose tau_g (C, n) N m, J (C, 3, n) m/rad, tau_max (C, n) N m, contact points (C, 3) m and
the CoM (3,) m in {W}, the weight W (N) and, for the tangential variant, the pinned normal
forces (C,) N. Out: HiGHS' column-wise matrix (start (2 + 6C,), index (nnz,), value
(nnz,)), the costs and column bounds (1 + 6C,) and the row bounds (2 C n + 10 C + 6,) of
exactly the LP that :func:`pipeline.gait.lp.build_lp` writes as dense matrices:
the same variables (t, f (3C), s (3C)) and the same rows in the same order --

    rows 0 .. R-1        "+" torque rows  -(J^T f)_j / tau_max,j - t <= -g_j   (R = C n)
    rows R .. 2R-1       "-" torque rows  +(J^T f)_j / tau_max,j - t <= +g_j   (g = tau_g/tau_max)
    rows 2R .. 2R+4C-1   friction pyramid, 4 per foot               <= 0
    rows .. 2R+10C-1     effort slacks +-f_k - s_k, 6 per foot      <= 0
    last 6 rows          G f = [0, 0, W, 0, 0, 0]   (eq. 2.28, moments about the CoM)

-- so the duals HiGHS returns keep the layout of ``build_lp``'s ``b_ub`` and ``b_eq``.

Only two blocks of the matrix depend on the pose: the torque rows' entries -+J^T / tau_max
(2 C n 3 of them) and the moment rows of the grasp matrix, [r_i]x with r_i = p_i - c
(6 per foot, eq. 2.29). Their positions in the value array are fixed per shape and computed
once, so a pose costs two scatters into a copy of the constant template.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from pipeline.gait.errors import OptimisationError

EPSILON_PER_N = 1e-7

# entries of [r]x (rows m_x, m_y, m_z; columns f_x, f_y, f_z): (row, column, r component, sign)
_SKEW = ((0, 1, 2, -1.0), (0, 2, 1, 1.0), (1, 0, 2, 1.0), (1, 2, 0, -1.0), (2, 0, 1, -1.0),
         (2, 1, 0, 1.0))


@functools.lru_cache(maxsize=32)
def constant_rows(c_count: int, mu_s: float) -> np.ndarray:
    """The rows of the LP that do not depend on the pose (read-only, (10 C, 1 + 6 C)): per
    foot the friction pyramid +-f_x, +-f_y <= mu_c f_z, mu_c = mu_s / sqrt(2) (4 rows, eqs.
    6.8-6.14), then +-f_k <= s_k (6 rows, eqs. 6.17-6.22)."""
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


@dataclass(frozen=True)
class LPLayout:
    """The LP of one shape in HiGHS' column-wise form (module docstring). ``value``,
    ``cost`` and the bound arrays are read-only templates: the pose-dependent entries of
    ``value`` are zero, the weight and the torque rows' right-hand sides are zero, the f_z
    columns are bounded below by 0 (the full variant's no-pull bound)."""

    c_count: int
    n: int
    n_col: int
    n_row: int
    n_ub: int
    start: np.ndarray
    index: np.ndarray
    value: np.ndarray
    cost: np.ndarray
    col_lower: np.ndarray
    col_upper: np.ndarray
    row_lower: np.ndarray
    row_upper: np.ndarray
    torque_pos: np.ndarray
    """(2, C n 3) positions in ``value`` of the "+" and "-" torque rows' entries, in the
    order of (J^T / tau_max) (C, n, 3) raveled."""
    moment_pos: np.ndarray
    """(6 C,) positions in ``value`` of the moment rows' entries ..."""
    moment_src: np.ndarray
    """... (6 C,) the index into r.ravel() (C, 3) each one is ..."""
    moment_sign: np.ndarray
    """... (6 C,) times this sign."""
    fz_cols: np.ndarray
    """(C,) the columns of the normal forces f_z,i."""
    col_of: np.ndarray
    """(nnz,) the column of each entry (``index`` holds the rows) ..."""
    row_major: np.ndarray
    """... and (nnz,) each entry's rank in row-major order."""

    def values(self, jac: np.ndarray, tau_max: np.ndarray, contacts: np.ndarray,
               com: np.ndarray) -> np.ndarray:
        """The matrix values (nnz,) at a pose: J (C, 3, n), tau_max (C, n), contacts (C, 3),
        com (3,)."""
        v = self.value.copy()
        jt = (jac.transpose(0, 2, 1) / tau_max[..., None]).ravel()  # (C n 3,)
        v[self.torque_pos[0]] = -jt
        v[self.torque_pos[1]] = jt
        v[self.moment_pos] = self.moment_sign * (contacts - com).ravel()[self.moment_src]
        return v

    def row_bounds(self, tau_grav: np.ndarray, tau_max: np.ndarray, weight_n: float
                   ) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) (n_row,) at a pose: tau_g, tau_max (C, n), the weight W (N)."""
        g = (tau_grav / tau_max).ravel()
        rows = len(g)
        lo, hi = self.row_lower.copy(), self.row_upper.copy()
        hi[:rows] = -g
        hi[rows:2 * rows] = g
        lo[self.n_ub + 2] = hi[self.n_ub + 2] = weight_n
        return lo, hi

    def col_bounds(self, fz_fixed: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) (n_col,): the templates, or with the normal forces pinned to
        ``fz_fixed`` (C,) N (the tangential variant)."""
        if fz_fixed is None:
            return self.col_lower, self.col_upper
        lo, hi = self.col_lower.copy(), self.col_upper.copy()
        lo[self.fz_cols] = hi[self.fz_cols] = fz_fixed
        return lo, hi


@functools.lru_cache(maxsize=32)
def lp_layout(c_count: int, n: int, mu_s: float, eps: float = EPSILON_PER_N) -> LPLayout:
    """The layout of the LP with ``c_count`` loaded feet of ``n`` joints and friction
    ``mu_s`` (module docstring); cached per shape."""
    r_rows = c_count * n
    n_col = 1 + 6 * c_count
    fixed = constant_rows(c_count, mu_s)
    n_ub = 2 * r_rows + len(fixed)
    # COO triplets; tag: -1 constant, 0/1 "+"/"-" torque entry, 2 moment entry
    foot, joint, comp = (a.ravel() for a in np.meshgrid(np.arange(c_count), np.arange(n),
                                                         np.arange(3), indexing="ij"))
    t_rows = np.arange(2 * r_rows)
    f_rows, f_cols = np.nonzero(fixed)
    sk = np.array(_SKEW)
    m_foot = np.repeat(np.arange(c_count), len(sk))
    m_row = n_ub + 3 + np.tile(sk[:, 0], c_count).astype(int)
    m_col = 1 + 3 * m_foot + np.tile(sk[:, 1], c_count).astype(int)
    m_src = 3 * m_foot + np.tile(sk[:, 2], c_count).astype(int)
    m_sign = np.tile(sk[:, 3], c_count)
    e_foot, e_comp = np.divmod(np.arange(3 * c_count), 3)
    rows = np.concatenate([t_rows, foot * n + joint, r_rows + foot * n + joint,
                           2 * r_rows + f_rows, n_ub + e_comp, m_row])
    cols = np.concatenate([np.zeros(2 * r_rows, int), 1 + 3 * foot + comp, 1 + 3 * foot + comp,
                           f_cols, 1 + 3 * e_foot + e_comp, m_col])
    vals = np.concatenate([np.full(2 * r_rows, -1.0), np.zeros(2 * len(foot)),
                           fixed[f_rows, f_cols], np.ones(3 * c_count), np.zeros(len(m_row))])
    tag = np.concatenate([np.full(2 * r_rows, -1), np.zeros(len(foot), int),
                          np.ones(len(foot), int), np.full(len(f_rows), -1),
                          np.full(3 * c_count, -1), np.full(len(m_row), 2)])
    order = np.lexsort((rows, cols))  # column-major, rows ascending within a column
    where = np.empty_like(order)
    where[order] = np.arange(len(order))  # COO entry -> position in the CSC arrays
    start = np.searchsorted(cols[order], np.arange(n_col + 1)).astype(np.int32)
    zc = 1 + 3 * np.arange(c_count) + 2
    cost = np.zeros(n_col)
    cost[0] = 1.0
    cost[1 + 3 * c_count:] = eps
    col_lower = np.full(n_col, -np.inf)
    col_lower[0] = 0.0
    col_lower[1 + 3 * c_count:] = 0.0
    col_lower[zc] = 0.0
    n_row = n_ub + 6
    row_lower = np.concatenate([np.full(n_ub, -np.inf), np.zeros(6)])
    out = LPLayout(c_count=c_count, n=n, n_col=n_col, n_row=n_row, n_ub=n_ub,
                   start=start, index=rows[order].astype(np.int32), value=vals[order],
                   cost=cost, col_lower=col_lower, col_upper=np.full(n_col, np.inf),
                   row_lower=row_lower, row_upper=np.zeros(n_row),
                   torque_pos=np.stack([where[tag == 0], where[tag == 1]]),
                   moment_pos=where[tag == 2], moment_src=m_src, moment_sign=m_sign,
                   fz_cols=zc, col_of=cols[order], row_major=row_major_rank(rows[order],
                                                                        cols[order]))
    for a in (out.start, out.index, out.value, out.cost, out.col_lower, out.col_upper,
              out.row_lower, out.row_upper, out.torque_pos, out.moment_pos,
              out.moment_src, out.moment_sign, out.fz_cols, out.col_of, out.row_major):
        a.flags.writeable = False
    return out


def row_major_rank(rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """(nnz,) the rank of each entry (row, column) in row-major order."""
    rank = np.empty(len(rows), np.int64)
    rank[np.lexsort((cols, rows))] = np.arange(len(rows))
    return rank


def check_lp_options(variant: str, mu_s: float, fz_fixed: np.ndarray | None, c_count: int
                     ) -> None:
    """Raise OptimisationError for an unknown variant, a negative or non-finite mu_s, or a
    tangential LP without its C pinned normal forces."""
    if variant not in ("full", "tangential"):
        raise OptimisationError(f"LP variant must be 'full' or 'tangential', got {variant!r}")
    if not math.isfinite(mu_s) or mu_s < 0:
        raise OptimisationError(f"friction coefficient mu_s must be >= 0, got {mu_s!r}")
    if variant == "tangential" and (fz_fixed is None or np.shape(fz_fixed) != (c_count,)):
        raise OptimisationError("the tangential LP needs the normal forces fz_fixed (C,)")


@dataclass(frozen=True)
class LPArrays:
    """One LP in HiGHS' column-wise form: start (n_col + 1,), index (nnz,) rows, value
    (nnz,), col_of (nnz,) columns, row_major (nnz,) row-major ranks; cost and column bounds
    (n_col,), row bounds (n_row,); the first n_ub rows are the inequalities; ``pinned``
    columns have equal bounds."""

    start: np.ndarray
    index: np.ndarray
    value: np.ndarray
    col_of: np.ndarray
    row_major: np.ndarray
    cost: np.ndarray
    col_lower: np.ndarray
    col_upper: np.ndarray
    row_lower: np.ndarray
    row_upper: np.ndarray
    n_ub: int
    pinned: int

    @property
    def key(self) -> tuple[int, int, int]:
        """The shape a basis carries over between: (rows, columns, pinned columns)."""
        return len(self.row_lower), len(self.cost), self.pinned


def pose_arrays(tau_grav: np.ndarray, jac: np.ndarray, tau_max: np.ndarray,
                contacts: np.ndarray, com: np.ndarray, weight_n: float, mu_s: float,
                variant: str, fz_fixed: np.ndarray | None) -> LPArrays:
    """The LP of one pose (the arguments of :func:`pipeline.gait.lp.force_lp`) in its
    shape's layout; raises OptimisationError for bad options (:func:`check_lp_options`)."""
    c_count, n = tau_grav.shape
    check_lp_options(variant, mu_s, fz_fixed, c_count)
    lay = lp_layout(c_count, n, float(mu_s))
    tangential = variant == "tangential"
    cl, cu = lay.col_bounds(fz_fixed if tangential else None)
    lo, hi = lay.row_bounds(tau_grav, tau_max, weight_n)
    return LPArrays(start=lay.start, index=lay.index,
                    value=lay.values(jac, tau_max, contacts, com),
                    col_of=lay.col_of, row_major=lay.row_major, cost=lay.cost, col_lower=cl,
                    col_upper=cu, row_lower=lo, row_upper=hi, n_ub=lay.n_ub,
                    pinned=c_count if tangential else 0)
