"""The body shift that maximises a stance's NESM on a slope (thesis §3.3.2, Fig. 3.4).

In: a robot, a :class:`~pipeline.gait.slope.Slope` and a stance (a
:class:`~pipeline.gait.skeleton.Waypoint`: base pose (7,), joint angles (J,) rad, contacts
(L, 3) m in {W}, lift heights (L,) m; the feet with lift <= 0 are loaded). Out: a
:class:`NesmOptimum`: the shift [x, y] (m, {W}) of the body parallel to the ground (the feet
fixed, every trial's joint angles from the IK and its CoM from the kinematics) at which the
NESM (eqs. 3.1-3.8, :func:`~pipeline.gait.slope.stance_nesm`) is largest, the NESM there and
at the start, and the interval of uphill shifts over which the NESM stays within
:data:`NESM_TIE_M` of its maximum.

The NESM is a minimum over the support polygon's edges, so its maximum is a kink (ATHLETE on
10 deg: the uphill and downhill edges balance, 0.22 m uphill in the thesis) or a plateau: a
stance whose side edges run up the slope (a quadruped's rectangle) keeps the same side-edge
NESM under any shift along them, since the shift moves the CoM parallel to those edges; only
the legs' own masses, which move with the joint angles, tilt that plateau by a fraction of a
millimetre. Shifts whose NESM lies within :data:`NESM_TIE_M` of the maximum are therefore
counted as tied, and the optimum reported is the centre of that tie set (convex: the NESM is
quasi-concave in the shift, each edge's rise growing with the CoM's distance inside it):

1. the maximum: a batched grid over +-``span`` (default the footprint radius, the mean
   horizontal distance of the loaded feet from their centroid), then grids zoomed around the
   best point (each one batched IK call) down to :data:`RESOLUTION` of the span;
2. the centre: from the best point, the chord of the tie set along the uphill direction, its
   midpoint, the chord across the slope through that, its midpoint, the uphill chord again
   (each chord's ends found by batched 1-D grids refined between the last point in and the
   first out). On a kink the tie set is a few millimetres wide and the centre is the kink;
   on a plateau it is the shift that leaves the most room before an uphill or downhill edge
   becomes the limiting one.

A shift at which a leg cannot reach its foot scores -inf
(:func:`~pipeline.gait.slope.ik_with_reach`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pipeline.gait.skeleton import Waypoint
from pipeline.gait.slope import Slope, ik_with_reach, stance_nesm
from pipeline.robot.model import Robot

NESM_TIE_M = 1e-3
"""NESMs within this (m of rise per unit weight) of the maximum count as tied: a millimetre,
above the fraction of a millimetre by which the legs' masses tilt a plateau."""
RESOLUTION = 1e-3
"""The zoomed grids stop at this fraction of the span, and the chord ends are found to it."""
COARSE_N = 17
"""Points per axis of the first grid (an odd count: the start stance is on it)."""
ZOOM_N = 9
"""Points per axis of each zoomed grid, over +-2 spacings of the previous grid."""
CHORD_N = 33
"""Points of the first 1-D grid of a chord, over +-span; each refinement has 9."""


@dataclass(frozen=True)
class NesmOptimum:
    """The body shift [x, y] (m, {W}) maximising a stance's NESM (the centre of the shifts
    within :data:`NESM_TIE_M` of the maximum, module docstring), the feet fixed; the NESM (m)
    at the start and at the optimum, the largest NESM found, and ``tie_uphill_m``
    (lo, hi): the uphill shifts (m along the uphill direction) through the optimum between
    which the NESM stays within :data:`NESM_TIE_M` of that maximum."""

    shift_xy_m: np.ndarray
    nesm_start_m: float
    nesm_optimum_m: float
    nesm_max_m: float
    tie_uphill_m: tuple[float, float]


def _stance_scorer(robot: Robot, slope: Slope, waypoint: Waypoint
                   ) -> Callable[[np.ndarray, bool], np.ndarray]:
    """score(xy (M, 2) m, exact) -> NESM (M,) m of the stance with the body shifted by xy in
    {W} along the ground (z follows the plane), -inf where a leg cannot reach."""
    contacts = np.asarray(waypoint.contacts_world_m, float)
    loaded = np.asarray(waypoint.lift_m) <= 0

    def score(xy: np.ndarray, exact: bool = False) -> np.ndarray:
        xy = np.atleast_2d(np.asarray(xy, float))
        b = np.tile(waypoint.base_pose, (len(xy), 1))
        b[:, :2] += xy
        b[:, 2] += math.tan(slope.angle_rad) * (xy @ slope.uphill[:2])
        c = np.ascontiguousarray(np.broadcast_to(contacts, (len(xy), *contacts.shape)))
        q, bad = ik_with_reach(robot, b, c, waypoint.q_rad, exact)
        val = stance_nesm(robot, b, q, c, np.broadcast_to(loaded, (len(xy), len(loaded))))
        return np.where(bad.any(axis=1), -np.inf, val)

    return score


def _grid(centre: np.ndarray, half: float, n: int) -> tuple[np.ndarray, float]:
    g = np.linspace(-half, half, n)
    pts = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2) + centre
    return pts, float(g[1] - g[0])


def _maximum(score: Callable[[np.ndarray, bool], np.ndarray], span: float
             ) -> tuple[np.ndarray, float]:
    """(shift (2,), NESM) at the largest NESM: a coarse grid, then zoomed grids."""
    pts, step = _grid(np.zeros(2), span, COARSE_N)
    vals = score(pts, False)
    best = pts[int(np.argmax(vals))]
    top = float(vals.max())
    while step > RESOLUTION * span:
        pts, new_step = _grid(best, 2.0 * step, ZOOM_N)
        vals = score(pts, False)
        if vals.max() > top:
            best, top = pts[int(np.argmax(vals))], float(vals.max())
        step = new_step
    return best, top


def _chord(score: Callable[[np.ndarray, bool], np.ndarray], p: np.ndarray, d: np.ndarray,
           floor: float, span: float) -> tuple[float, float]:
    """(lo, hi) m: the ends of the run of p + s d (s in m, |d| = 1) through s = 0 on which
    the NESM stays >= ``floor`` (p itself in it)."""
    s = np.linspace(-span, span, CHORD_N)
    s = np.sort(np.r_[s, 0.0])
    inside = score(p + s[:, None] * d, False) >= floor
    i0 = int(np.flatnonzero(s == 0.0)[0])
    inside[i0] = True
    ends = []
    for sign in (-1, 1):
        i = i0
        while 0 <= i + sign < len(s) and inside[i + sign]:
            i += sign
        if not 0 <= i + sign < len(s):
            ends.append(float(s[i]))
            continue
        a, b = float(s[i]), float(s[i + sign])  # a inside, b outside
        while abs(b - a) > RESOLUTION * span:
            t = np.linspace(a, b, 9)
            ok = score(p + t[:, None] * d, False) >= floor
            ok[0] = True
            k = int(np.flatnonzero(~ok)[0]) if (~ok).any() else len(t)
            a, b = (float(t[k - 1]), float(t[k])) if k < len(t) else (float(t[-1]), b)
        ends.append(a)
    return ends[0], ends[1]


def footprint_radius_m(waypoint: Waypoint) -> float:
    """Mean horizontal distance (m) of the loaded feet from their centroid."""
    c = np.asarray(waypoint.contacts_world_m, float)[np.asarray(waypoint.lift_m) <= 0, :2]
    return float(np.linalg.norm(c - c.mean(axis=0), axis=1).mean())


def nesm_optimum_shift(robot: Robot, slope: Slope, waypoint: Waypoint,
                       span_m: float | None = None) -> NesmOptimum:
    """The NESM-maximising body shift of ``waypoint``'s stance on ``slope`` (module
    docstring), searched over +-``span_m`` (default :func:`footprint_radius_m`)."""
    span = footprint_radius_m(waypoint) if span_m is None else float(span_m)
    score = _stance_scorer(robot, slope, waypoint)
    best, top = _maximum(score, span)
    floor = top - NESM_TIE_M
    up = np.asarray(slope.uphill[:2], float)
    across = np.array([-up[1], up[0]])
    p = best.copy()
    tie = (float(p @ up), float(p @ up))
    for d in (up, across, up):
        lo, hi = _chord(score, p, d, floor, span)
        p = p + 0.5 * (lo + hi) * d
        if d is up:
            along = float(p @ up)
            tie = (along + 0.5 * (lo - hi), along + 0.5 * (hi - lo))
    start = float(score(np.zeros((1, 2)), True)[0])
    at = float(score(p[None], True)[0])
    return NesmOptimum(shift_xy_m=p, nesm_start_m=start, nesm_optimum_m=at, nesm_max_m=top,
                       tie_uphill_m=tie)
