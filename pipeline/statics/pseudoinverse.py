"""Zero-interaction (least-norm, pseudo-inverse) contact forces, thesis section 2.2.1.

In: contact points (N, L, 3) m and centre of mass (N, 3) m in {W}, weight (N,) or scalar N,
loaded-foot mask (N, L) bool. Out: forces (N, L, 3) N in {W}, zero on unloaded feet.

The balance equations (eqs. 2.5-2.6, 2.28-2.29) Gamma f = [-f_g; 0] are written with moments
about the centre of mass, r_i = p_i - c, and the minimum-norm solution
f = Gamma^T (Gamma Gamma^T)^-1 [-f_g; 0] is taken over the loaded feet only. It is the
solution with no internal (interaction) forces between the feet and equals the spring-mass
solution for equal, isotropic, very stiff springs (tested).
"""

from __future__ import annotations

import numpy as np

from pipeline.errors import InputValueError, StaticsError
from pipeline.robot.model import GRAVITY_WORLD_M_S2

MIN_LOADED_FEET = 3


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices (..., 3, 3) of vectors (..., 3): skew(a) @ b == a x b."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    o = np.zeros_like(x)
    return np.stack([np.stack([o, -z, y], -1), np.stack([z, o, -x], -1),
                     np.stack([-y, x, o], -1)], -2)


def check_loaded(loaded: np.ndarray, n_samples: int, n_legs: int) -> np.ndarray:
    """(N, L) bool mask; raises StaticsError naming the first sample with < 3 loaded feet."""
    mask = np.broadcast_to(np.asarray(loaded, dtype=bool), (n_samples, n_legs))
    count = mask.sum(axis=1)
    if (count < MIN_LOADED_FEET).any():
        i = int(np.flatnonzero(count < MIN_LOADED_FEET)[0])
        raise StaticsError(
            f"sample {i} has {int(count[i])} loaded feet ({np.flatnonzero(mask[i]) + 1} "
            f"1-based); static balance needs at least {MIN_LOADED_FEET}"
        )
    return mask


def grasp_matrix(contact_world_m: np.ndarray, com_world_m: np.ndarray) -> np.ndarray:
    """Gamma (N, 6, 3L) of eq. 2.29: rows force balance, then moments about the CoM."""
    n, n_legs, _ = contact_world_m.shape
    r = contact_world_m - com_world_m[:, None, :]
    top = np.broadcast_to(np.eye(3), (n, n_legs, 3, 3))
    bottom = skew(r)
    gamma = np.concatenate([top, bottom], axis=2)  # (N, L, 6, 3)
    return gamma.transpose(0, 2, 1, 3).reshape(n, 6, 3 * n_legs)


def zero_interaction_forces(contact_world_m: np.ndarray, com_world_m: np.ndarray,
                            weight_n: float | np.ndarray, loaded: np.ndarray) -> np.ndarray:
    """Least-norm contact forces (N, L, 3) N balancing the weight (see module docstring).

    Raises StaticsError for fewer than three loaded feet or a degenerate (e.g. collinear)
    support; InputValueError for non-finite inputs.
    """
    p = np.asarray(contact_world_m, dtype=float)
    c = np.asarray(com_world_m, dtype=float)
    if p.ndim != 3 or p.shape[2] != 3 or c.shape != (p.shape[0], 3):
        raise InputValueError(
            f"contact points must be (N, L, 3) and CoM (N, 3); got {p.shape} and {c.shape}"
        )
    if not (np.isfinite(p).all() and np.isfinite(c).all()):
        raise InputValueError("contact points or centre of mass contain NaN or inf")
    n, n_legs, _ = p.shape
    mask = check_loaded(loaded, n, n_legs)
    w = np.broadcast_to(np.asarray(weight_n, dtype=float), (n,))
    gamma = grasp_matrix(p, c) * np.repeat(mask, 3, axis=1)[:, None, :]
    rhs = np.zeros((n, 6))
    rhs[:, :3] = -w[:, None] * GRAVITY_WORLD_M_S2 / np.linalg.norm(GRAVITY_WORLD_M_S2)
    ggt = gamma @ gamma.transpose(0, 2, 1)
    cond = np.linalg.cond(ggt)
    if (~np.isfinite(cond) | (cond > 1e12)).any():
        i = int(np.flatnonzero(~np.isfinite(cond) | (cond > 1e12))[0])
        raise StaticsError(
            f"sample {i}: the loaded feet {np.flatnonzero(mask[i]) + 1} do not span a support "
            "(collinear or coincident contact points); load non-collinear feet"
        )
    lam = np.linalg.solve(ggt, rhs[..., None])[..., 0]
    f = np.einsum("nij,ni->nj", gamma, lam)
    return f.reshape(n, n_legs, 3)
