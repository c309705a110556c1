"""Static stability margins of a support pattern (thesis §3.3, eqs. 3.1-3.8).

In: contact points (L, 3) m in {W} (z up), a loaded-foot mask (L,) and the centre of mass (3,) m.
Out: the static stability margin SSM (m), its conservative variant and the normalised energy
stability margin NESM (m).

* SSM (§3.3.1): signed distance from the vertical projection of the CoM to the nearest edge of
  the polygon of support (convex hull of the loaded contact points projected on the ground);
  negative when the projection lies outside (the robot tips).
* Conservative SSM (§3.3.1, Fig. 3.3b): the same distance to the intersection of the support
  polygons of every subset "loaded feet minus one" (a failed leg); NaN with < 4 loaded feet. For a
  point inside all of them it equals the minimum of their SSMs, which is what is computed.
* NESM (eqs. 3.1-3.8): min over hull edges i of Delta h_i = |R_i| (1 - cos theta) cos gamma,
  R_i the shortest vector from the CoM to the edge's axis, theta its angle to the vertical plane
  through the edge (eqs. 3.6-3.7), gamma the edge's inclination (eq. 3.8); signed like the SSM.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np


def convex_hull_ccw(points_xy: np.ndarray) -> np.ndarray:
    """Indices of the convex hull of (K, 2) points, counter-clockwise (monotone chain)."""
    pts = np.asarray(points_xy, dtype=float)
    order = np.lexsort((pts[:, 1], pts[:, 0]))

    def cross(o: int, a: int, b: int) -> float:
        return float((pts[a, 0] - pts[o, 0]) * (pts[b, 1] - pts[o, 1])
                     - (pts[a, 1] - pts[o, 1]) * (pts[b, 0] - pts[o, 0]))

    lower: list[int] = []
    for i in order:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], int(i)) <= 1e-12:
            lower.pop()
        lower.append(int(i))
    upper: list[int] = []
    for i in order[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], int(i)) <= 1e-12:
            upper.pop()
        upper.append(int(i))
    return np.array(lower[:-1] + upper[:-1], dtype=int)


def _edge_distances(hull_xy: np.ndarray, point_xy: np.ndarray) -> np.ndarray:
    """Signed distances (positive inside) of a point to each edge of a CCW polygon (H, 2)."""
    a = hull_xy
    b = np.roll(hull_xy, -1, axis=0)
    e = b - a
    length = np.linalg.norm(e, axis=1)
    inward = np.stack([-e[:, 1], e[:, 0]], axis=1) / length[:, None]
    return np.einsum("hi,hi->h", point_xy[None, :] - a, inward)


def static_stability_margin(contact_world_m: np.ndarray, loaded: np.ndarray,
                            com_world_m: np.ndarray) -> float:
    """SSM (m) of the loaded feet (§3.3.1); -inf if fewer than three span a polygon."""
    pts = np.asarray(contact_world_m, float)[np.asarray(loaded, bool), :2]
    if len(pts) < 3:
        return float("-inf")
    hull = convex_hull_ccw(pts)
    if len(hull) < 3:
        return float("-inf")
    return float(_edge_distances(pts[hull], np.asarray(com_world_m, float)[:2]).min())


def conservative_stability_margin(contact_world_m: np.ndarray, loaded: np.ndarray,
                                  com_world_m: np.ndarray) -> float:
    """SSM (m) over the conservative support polygon (Fig. 3.3b); NaN with < 4 loaded feet."""
    idx = np.flatnonzero(np.asarray(loaded, bool))
    if len(idx) < 4:
        return float("nan")
    margins = []
    for keep in combinations(idx, len(idx) - 1):
        mask = np.zeros(len(loaded), bool)
        mask[list(keep)] = True
        margins.append(static_stability_margin(contact_world_m, mask, com_world_m))
    return float(min(margins))


def nesm(contact_world_m: np.ndarray, loaded: np.ndarray, com_world_m: np.ndarray) -> float:
    """Normalised energy stability margin (m), eqs. 3.1-3.8, signed like the SSM."""
    p = np.asarray(contact_world_m, float)
    c = np.asarray(com_world_m, float)
    pts = p[np.asarray(loaded, bool)]
    if len(pts) < 3:
        return float("-inf")
    hull = convex_hull_ccw(pts[:, :2])
    if len(hull) < 3:
        return float("-inf")
    r1 = pts[hull]
    r2 = np.roll(r1, -1, axis=0)
    big_l = r2 - r1  # eq. 3.4
    l_hat = big_l / np.linalg.norm(big_l, axis=1, keepdims=True)  # eq. 3.5
    foot = r1 + np.einsum("hi,hi->h", c - r1, l_hat)[:, None] * l_hat
    big_r = foot - c  # shortest vector CoM -> rotation axis
    r_norm = np.linalg.norm(big_r, axis=1)
    n_hat = np.cross(l_hat, np.array([0.0, 0.0, -1.0]))  # eq. 3.6
    n_hat /= np.linalg.norm(n_hat, axis=1, keepdims=True)
    cos_arg = np.clip(np.abs(np.einsum("hi,hi->h", big_r, n_hat)) / r_norm, -1.0, 1.0)
    theta = np.pi / 2 - np.arccos(cos_arg)  # eq. 3.7
    gamma = np.pi / 2 - np.arccos(np.clip(-l_hat[:, 2], -1.0, 1.0))  # eq. 3.8
    dh = r_norm * (1.0 - np.cos(theta)) * np.cos(gamma)  # eq. 3.3
    inside = _edge_distances(r1[:, :2], c[:2]) >= 0
    dh = np.where(inside, dh, -dh)
    return float(dh.min())  # eq. 3.1
