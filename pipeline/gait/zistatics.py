"""Zero-interaction (pseudo-inverse) forces and their variation, for one pose (thesis §2.2.1).

In: loaded contact points P (C, 3) m and the CoM c (3,) in {W}, the weight W (N); optionally the
rates dP (D, C, 3) and dc (D, 3) along D directions. Out: forces f (C, 3) N (ground on robot)
and their rates df (D, C, 3).

f = G^T lambda, lambda = (G G^T)^-1 w, w = [0, 0, W, 0, 0, 0], G = [I ... I; [r_i]x ...] with
r_i = p_i - c (eqs. 2.28-2.29). Differentiating, with A = G G^T:
    df = dG^T lambda + G^T dlambda,   dlambda = -A^-1 (dG f + G dG^T lambda).
The least-norm solution does not depend on the moment reference point (a row operation), so the
CoM-referenced G is used as in :func:`pipeline.statics.pseudoinverse.zero_interaction_forces`.

G's structure is used instead of the (6, 3C) matrix itself (same maths, no 6 x 3C products):
with R = sum_i r_i,
    A = [[C I, -[R]x], [[R]x, sum_i (|r_i|^2 I - r_i r_i^T)]],
    (G^T lambda)_i = lambda_f + lambda_m x r_i,
    dG f = [0; sum_i dr_i x f_i],   (dG^T lambda)_i = u_i = lambda_m x dr_i,
    G dG^T lambda = [sum_i u_i; sum_i r_i x u_i]
(lambda = [lambda_f; lambda_m]); tested against the explicit grasp matrix's least-norm solution
and finite differences (``tests/gait/test_gait_gradients.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.errors import StaticsError
from pipeline.robot.kinematics import cross3, cross_matrices
from pipeline.statics.pseudoinverse import grasp_matrix

MAX_CONDITION = 1e12
"""Largest condition number of A = G G^T: beyond it the loaded feet do not span a support."""


def grasp(points: np.ndarray, com: np.ndarray) -> np.ndarray:
    """G (6, 3C) of eq. 2.29 with moments about ``com``, for one pose: points (C, 3), com (3,)
    (:func:`pipeline.statics.pseudoinverse.grasp_matrix` on a batch of one)."""
    return grasp_matrix(points[None], com[None])[0]


def _cross_matrix(v: np.ndarray) -> np.ndarray:
    """[v]x (3, 3) of one vector (3,)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def grasp_gram(r: np.ndarray) -> np.ndarray:
    """A = G G^T (6, 6) for the lever arms r_i = p_i - c (C, 3) m (module docstring)."""
    a = np.empty((6, 6))
    a[:3, :3] = len(r) * np.eye(3)
    rx = _cross_matrix(r.sum(axis=0))
    a[:3, 3:] = -rx
    a[3:, :3] = rx
    a[3:, 3:] = np.einsum("ci,ci->", r, r) * np.eye(3) - r.T @ r
    return a


@dataclass(frozen=True)
class ZeroInteraction:
    """The least-norm solution at one pose, kept for its rates: lever arms r (C, 3) m,
    A^-1 (6, 6), lambda (6,) and the forces f (C, 3) N (module docstring)."""

    lever: np.ndarray
    gram_inv: np.ndarray
    lam: np.ndarray
    forces: np.ndarray

    def rates(self, d_points: np.ndarray | None, d_com: np.ndarray) -> np.ndarray:
        """df (D, C, 3) for the rates dP (D, C, 3) (None: fixed points) and dc (D, 3)."""
        r, lam_m = self.lever, self.lam[3:]
        c = len(r)
        dr = (-d_com[:, None, :] if d_points is None else d_points - d_com[:, None, :])
        dr = np.broadcast_to(dr, (len(d_com), c, 3))  # (D, C, 3)
        # [lam_m]x, [r_i]x and [f_i]x: the cross products as matrix products
        mats = cross_matrices(np.concatenate([lam_m[None], r, self.forces]))
        r_x, f_x = mats[1:c + 1], mats[c + 1:]
        u = dr @ mats[0].T  # lam_m x dr_i
        rhs = np.empty((len(d_com), 6))
        rhs[:, :3] = u.sum(axis=1)
        # sum_i dr_i x f_i = -sum_i [f_i]x dr_i;  sum_i r_i x u_i = sum_i [r_i]x u_i
        rhs[:, 3:] = np.einsum("cij,dcj->di", r_x, u) - np.einsum("cij,dcj->di", f_x, dr)
        dlam = -rhs @ self.gram_inv.T  # (D, 6)
        # dlam_m x r_i = -[r_i]x dlam_m
        return np.asarray(u + dlam[:, None, :3] - np.einsum("cij,dj->dci", r_x, dlam[:, 3:]))


def zero_interaction_at(points: np.ndarray, com: np.ndarray, weight_n: float
                        ) -> ZeroInteraction:
    """The :class:`ZeroInteraction` of loaded points (C, 3) and CoM (3,) {W} m, weight N.
    Raises StaticsError for collinear points (cond A > :data:`MAX_CONDITION`)."""
    r = points - com
    a = grasp_gram(r)
    eig = np.linalg.eigvalsh(a)  # A is symmetric positive semi-definite: cond = max / min
    if not eig[0] > 0.0 or eig[-1] > MAX_CONDITION * eig[0]:
        raise StaticsError("loaded feet do not span a support (collinear contact points)")
    a_inv = np.linalg.inv(a)
    lam = a_inv[:, 2] * weight_n  # A^-1 w, w = W e_z (force rows)
    return ZeroInteraction(lever=r, gram_inv=a_inv, lam=lam, forces=lam[:3] + cross3(lam[3:], r))


def zero_interaction(points: np.ndarray, com: np.ndarray, weight_n: float,
                     d_points: np.ndarray | None = None, d_com: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray | None]:
    """(f (C, 3), df (D, C, 3) or None); see the module docstring."""
    zi = zero_interaction_at(points, com, weight_n)
    return zi.forces, (None if d_com is None else zi.rates(d_points, d_com))
