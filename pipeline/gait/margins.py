"""Static stability margins batched over poses (thesis §3.3, eqs. 3.1-3.8).

In: contact points P (B, L, 3) m in {W} (z up, gravity along -z), a loaded-foot mask (B, L)
and the centre of mass c (B, 3) m in {W}. Out: per pose the SSM, the conservative SSM and the
NESM (each (B,) m), the numbers :mod:`pipeline.gait.stability` computes one pose at a time
(its functions are the reference; the tests check the two agree on every move of a walk).

The polygon of support is the convex hull of the loaded feet projected on the ground. Instead
of building each hull, every ordered pair (i, j) of loaded feet is tested at once: it is an
edge of the counter-clockwise hull when every other loaded foot k lies on its left,
cross(r_j - r_i, r_k - r_i) >= -tol, and no other loaded foot on its line lies beyond either
end (the hull keeps only the extreme feet of a straight side). Per edge, with the same
arithmetic as the per-pose functions:

* the signed distance of the CoM's projection to the edge's line, positive inside
  (inward normal (-e_y, e_x) / |e|): the SSM is its minimum over the edges (§3.3.1);
* the conservative SSM (Fig. 3.3b): the minimum of the SSMs of the subsets "loaded feet minus
  one" (NaN with fewer than four loaded feet);
* the NESM: dh_i = |R_i| (1 - cos theta_i) cos gamma_i (eqs. 3.3-3.8, see
  :mod:`pipeline.gait.nesm`), negative where the CoM lies outside the edge; the NESM is the
  minimum (eq. 3.1).

Fewer than three loaded feet spanning a polygon: -inf (SSM, NESM). Every ordered pair of the
L legs is tested for every pose and subset: (B, L + 1, L, L, L) booleans, no loop over poses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

EDGE_TOL_M2 = 1e-12
"""Cross products (m^2) within this of zero count as on the edge's line (the per-pose hull's
tolerance, :func:`pipeline.gait.stability.convex_hull_ccw`)."""


@dataclass(frozen=True)
class Margins:
    """Per pose (B,) m: ssm_m, ssm_conservative_m, nesm_m (module docstring)."""

    ssm_m: np.ndarray
    ssm_conservative_m: np.ndarray
    nesm_m: np.ndarray


def _edges(xy: np.ndarray, loaded: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hull edges of every pose and foot subset: xy (B, L, 2) m, loaded (B, S, L) bool.
    Returns is_edge (B, S, L, L) (pair (i, j), counter-clockwise) and has_polygon (B, S)."""
    n_legs = xy.shape[1]
    e = xy[:, None, :, :] - xy[:, :, None, :]  # (B, i, j, 2): r_j - r_i
    cross = (e[:, :, :, None, 0] * e[:, :, None, :, 1]
             - e[:, :, :, None, 1] * e[:, :, None, :, 0])  # (B, i, j, k)
    len2 = np.einsum("bijk,bijk->bij", e, e)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.einsum("bijd,bikd->bijk", e, e) / len2[..., None]  # k along i -> j
    eye = np.eye(n_legs, dtype=bool)
    others = loaded[:, :, None, None, :] & ~eye[None, None, :, None, :] \
        & ~eye[None, None, None, :, :]  # (B, S, i, j, k): k loaded, k != i, j
    on_line = np.abs(cross) <= EDGE_TOL_M2
    beyond = (on_line & ((t < 0) | (t > 1)))[:, None]
    left = ~(others & ((cross < -EDGE_TOL_M2)[:, None] | beyond)).any(axis=4)
    pair = loaded[:, :, :, None] & loaded[:, :, None, :]
    is_edge = left & pair & (len2 > 1e-18)[:, None]
    strict = (others & (cross > EDGE_TOL_M2)[:, None]).any(axis=4)
    has_polygon = (is_edge & strict).any(axis=(2, 3))
    return is_edge, has_polygon


def _edge_distances(xy: np.ndarray, point_xy: np.ndarray) -> np.ndarray:
    """(B, i, j) signed distance (positive left) of point (B, 2) to the line r_i -> r_j,
    the arithmetic of :func:`pipeline.gait.stability.static_stability_margin`."""
    e = xy[:, None, :, :] - xy[:, :, None, :]
    length = np.linalg.norm(e, axis=3)
    with np.errstate(invalid="ignore", divide="ignore"):
        inward = np.stack([-e[..., 1], e[..., 0]], axis=3) / length[..., None]
    rel = point_xy[:, None, None, :] - xy[:, :, None, :]
    return np.einsum("bijh,bijh->bij", rel, inward)


def _edge_nesm(p: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(B, i, j) unsigned dh of the edge r_i -> r_j (eqs. 3.3-3.8), the arithmetic of
    :func:`pipeline.gait.stability.nesm`."""
    r1 = p[:, :, None, :]
    big_l = p[:, None, :, :] - r1  # eq. 3.4
    with np.errstate(invalid="ignore", divide="ignore"):
        l_hat = big_l / np.linalg.norm(big_l, axis=3, keepdims=True)  # eq. 3.5
        foot = r1 + np.einsum("bijh,bijh->bij", c[:, None, None, :] - r1, l_hat)[..., None] \
            * l_hat
        big_r = foot - c[:, None, None, :]  # shortest vector CoM -> rotation axis
        r_norm = np.linalg.norm(big_r, axis=3)
        n_hat = np.cross(l_hat, np.array([0.0, 0.0, -1.0]))  # eq. 3.6
        n_hat /= np.linalg.norm(n_hat, axis=3, keepdims=True)
        cos_arg = np.clip(np.abs(np.einsum("bijh,bijh->bij", big_r, n_hat)) / r_norm,
                          -1.0, 1.0)
        theta = np.pi / 2 - np.arccos(cos_arg)  # eq. 3.7
        gamma = np.pi / 2 - np.arccos(np.clip(-l_hat[..., 2], -1.0, 1.0))  # eq. 3.8
        return r_norm * (1.0 - np.cos(theta)) * np.cos(gamma)  # eq. 3.3


def support_margins(contact_world_m: np.ndarray, loaded: np.ndarray, com_world_m: np.ndarray
                    ) -> Margins:
    """SSM, conservative SSM and NESM of B stances (module docstring): contacts (B, L, 3) m,
    loaded (B, L) bool, CoM (B, 3) m, all in {W} with z up."""
    p = np.asarray(contact_world_m, float)
    ld = np.asarray(loaded, bool)
    c = np.asarray(com_world_m, float)
    n_b, n_legs = ld.shape
    # subset 0: the loaded feet; subset 1 + m: the loaded feet but leg m (a failed leg)
    subsets = np.concatenate([ld[:, None, :], ld[:, None, :] & ~np.eye(n_legs, dtype=bool)],
                             axis=1)
    xy = p[..., :2]
    is_edge, has_polygon = _edges(xy, subsets)
    dist = _edge_distances(xy, c[:, :2])
    ssm = np.where(is_edge, dist[:, None], np.inf).min(axis=(2, 3))
    ssm = np.where(has_polygon, ssm, -np.inf)
    counted = np.where(ld, ssm[:, 1:], np.inf)  # only subsets that drop a loaded foot
    conservative = np.where(ld.sum(axis=1) >= 4, counted.min(axis=1), np.nan)
    if n_b:
        dh = _edge_nesm(p, c)
        dh = np.where(dist >= 0, dh, -dh)
        nesm = np.where(is_edge[:, 0], dh, np.inf).min(axis=(1, 2))  # eq. 3.1
    else:
        nesm = np.zeros(0)
    return Margins(ssm_m=ssm[:, 0], ssm_conservative_m=conservative,
                   nesm_m=np.where(has_polygon[:, 0], nesm, -np.inf))
