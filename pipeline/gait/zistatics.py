"""Zero-interaction (pseudo-inverse) forces and their variation, for one pose (thesis §2.2.1).

In: loaded contact points P (C, 3) m and the CoM c (3,) in {W}, the weight W (N); optionally the
rates dP (D, C, 3) and dc (D, 3) along D directions. Out: forces f (C, 3) N (ground on robot)
and their rates df (D, C, 3).

f = G^T lambda, lambda = (G G^T)^-1 w, w = [0, 0, W, 0, 0, 0], G = [I ... I; [r_i]x ...] with
r_i = p_i - c (eqs. 2.28-2.29). Differentiating, with A = G G^T:
    df = dG^T lambda + G^T dlambda,   dlambda = -A^-1 (dG f + G dG^T lambda).
The least-norm solution does not depend on the moment reference point (a row operation), so the
CoM-referenced G is used as in :func:`pipeline.statics.pseudoinverse.zero_interaction_forces`.
"""

from __future__ import annotations

import numpy as np

from pipeline.errors import StaticsError
from pipeline.statics.pseudoinverse import grasp_matrix, skew


def grasp(points: np.ndarray, com: np.ndarray) -> np.ndarray:
    """G (6, 3C) of eq. 2.29 with moments about ``com``, for one pose: points (C, 3), com (3,)
    (:func:`pipeline.statics.pseudoinverse.grasp_matrix` on a batch of one)."""
    return grasp_matrix(points[None], com[None])[0]


def zero_interaction(points: np.ndarray, com: np.ndarray, weight_n: float,
                     d_points: np.ndarray | None = None, d_com: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray | None]:
    """(f (C, 3), df (D, C, 3) or None); see the module docstring."""
    g = grasp(points, com)
    a = g @ g.T
    if np.linalg.cond(a) > 1e12:
        raise StaticsError("loaded feet do not span a support (collinear contact points)")
    w = np.array([0.0, 0.0, weight_n, 0.0, 0.0, 0.0])
    lam = np.linalg.solve(a, w)
    f = g.T @ lam
    if d_com is None:
        return f.reshape(-1, 3), None
    d_count = len(d_com)
    dp = np.zeros((d_count, len(points), 3)) if d_points is None else d_points
    dr = dp - d_com[:, None, :]
    dg = np.zeros((d_count, 6, g.shape[1]))
    for i in range(len(points)):
        dg[:, 3:, 3 * i:3 * i + 3] = skew(dr[:, i])
    dlam = -np.linalg.solve(a[None], (np.einsum("dij,j->di", dg, f)
                                      + np.einsum("ij,dkj,k->di", g, dg, lam))[..., None])[..., 0]
    df = np.einsum("dji,j->di", dg, lam) + np.einsum("ji,dj->di", g, dlam)
    return f.reshape(-1, 3), df.reshape(d_count, -1, 3)
