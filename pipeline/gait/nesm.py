"""The normalised energy stability margin, batched over poses (thesis §3.3.2, eqs. 3.1-3.8).

In: contact points P (B, L, 3) m in {W} (z up, gravity along -z), a loaded-foot mask (B, L)
and the centre of mass c (B, 3) m in {W}. Out: the NESM (B,) m, one per pose.

The NESM is the least rise of the centre of mass, per unit weight, that tips the robot over an
edge of its polygon of support (the energy E_i = W dh_i, normalised by W, [Hirose 01]):

    NESM = min_i dh_i                                             (3.1)
    dh_i = h_max,i - h_0 = |R_i| (1 - cos theta_i) cos gamma_i     (3.2, 3.3)
    L_i = r_(i+1) - r_i,   L^_i = L_i / |L_i|                      (3.4, 3.5)
    n^_i = L^_i x (-Z^)                                            (3.6)
    theta_i = pi/2 - arccos(R_i . n^_i / |R_i|)                    (3.7)
    gamma_i = pi/2 - arccos(-L^_i,Z)                               (3.8)

R_i is the shortest vector from the CoM to edge i's axis (the line through r_i, r_(i+1)),
theta_i its angle to the vertical plane through the axis, gamma_i the axis' inclination. The
edges are those of the convex hull of the loaded feet projected on the horizontal plane: an
ordered pair (i, j) of loaded feet is an edge when every other loaded foot lies on its left
(counter-clockwise hull). A CoM whose vertical projection lies outside an edge has already
tipped over it: that edge's dh is counted negative (signed like the SSM of
:mod:`pipeline.gait.stability`), so NESM <= 0 means the stance cannot stand. Fewer than three
loaded feet spanning a polygon: -inf.

Batched: every ordered pair of the L legs is tested at once (B x L x L x L cross products), no
loop over poses; for L = 6 that is 216 products a pose. The per-pose
:func:`pipeline.gait.stability.nesm` computes the same number one pose at a time (tests check
they agree).
"""

from __future__ import annotations

import numpy as np

EDGE_TOL_M2 = 1e-12
"""Cross products (m^2) within this of zero count as on the edge's line (collinear feet)."""


def nesm_batch(contact_world_m: np.ndarray, loaded: np.ndarray, com_world_m: np.ndarray
               ) -> np.ndarray:
    """NESM (B,) m of B stances (module docstring): contacts (B, L, 3), loaded (B, L) bool,
    CoM (B, 3), all in {W} with z up."""
    p = np.asarray(contact_world_m, float)
    ld = np.asarray(loaded, bool)
    c = np.asarray(com_world_m, float)
    if p.ndim == 2:
        p, ld, c = p[None], ld[None], c[None]
    n_legs = p.shape[1]
    xy = p[..., :2]
    # edge (i, j): e = r_j - r_i in the horizontal plane; foot k is left of it if cross > 0
    e = xy[:, None, :, :] - xy[:, :, None, :]  # (B, i, j, 2)
    rel = xy[:, None, :, :] - xy[:, :, None, :]  # (B, i, k, 2): r_k - r_i
    cross = (e[:, :, :, None, 0] * rel[:, :, None, :, 1]
             - e[:, :, :, None, 1] * rel[:, :, None, :, 0])  # (B, i, j, k)
    others = ld[:, None, None, :] & ~np.eye(n_legs, dtype=bool)[None, :, :, None] \
        & ~np.eye(n_legs, dtype=bool)[None, None, :, :]
    left = np.where(others, cross >= -EDGE_TOL_M2, True).all(axis=3)
    length_xy = np.linalg.norm(e, axis=3)
    is_edge = left & ld[:, :, None] & ld[:, None, :] & (length_xy > 1e-9)
    # a polygon needs three loaded feet not on one line: some foot strictly left of an edge
    strict = np.where(others, cross > EDGE_TOL_M2, False).any(axis=3)
    has_polygon = (is_edge & strict).any(axis=(1, 2))
    big_l = p[:, None, :, :] - p[:, :, None, :]  # (B, i, j, 3), eq. 3.4
    norm_l = np.linalg.norm(big_l, axis=3, keepdims=True)
    l_hat = big_l / np.where(norm_l > 0, norm_l, 1.0)  # eq. 3.5
    r_i = p[:, :, None, :]
    to_c = c[:, None, None, :] - r_i
    foot = r_i + np.einsum("bijk,bijk->bij", to_c, l_hat)[..., None] * l_hat
    big_r = foot - c[:, None, None, :]  # shortest vector CoM -> axis
    r_norm = np.linalg.norm(big_r, axis=3)
    n_hat = np.cross(l_hat, np.array([0.0, 0.0, -1.0]))  # eq. 3.6
    n_norm = np.linalg.norm(n_hat, axis=3, keepdims=True)
    n_hat = n_hat / np.where(n_norm > 0, n_norm, 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos_arg = np.abs(np.einsum("bijk,bijk->bij", big_r, n_hat)) / r_norm
    theta = np.pi / 2 - np.arccos(np.clip(np.nan_to_num(cos_arg), 0.0, 1.0))  # eq. 3.7
    gamma = np.pi / 2 - np.arccos(np.clip(-l_hat[..., 2], -1.0, 1.0))  # eq. 3.8
    dh = r_norm * (1.0 - np.cos(theta)) * np.cos(gamma)  # eq. 3.3
    side = (e[..., 0] * (c[:, None, None, 1] - xy[:, :, None, 1])
            - e[..., 1] * (c[:, None, None, 0] - xy[:, :, None, 0]))
    dh = np.where(side >= 0, dh, -dh)
    out = np.where(is_edge, dh, np.inf).min(axis=(1, 2))  # eq. 3.1
    return np.where(has_polygon, out, -np.inf)
