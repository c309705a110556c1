"""Slips: a loaded foot that slides on the ground (thesis §7.5.4: ATHLETE slid downhill by up
to 5 cm on the 14° slope), from leg odometry and the IMU.

In: the joint-state times t (N,) s; every tire bottom's horizontal position in the level
body frame {H} (N, L, 2) m (the body frame turned by its tilt so that z is the vertical;
:mod:`pipeline.estimate.kinematic_pose`); the :class:`~pipeline.estimate.ground.Ground`
footfalls; which samples each foot moves on its own in {R} (N, L) bool
(:class:`~pipeline.estimate.motion.FootMotion`); the body heading (N,) rad; the log's
:class:`~pipeline.estimate.noise.Thresholds`. Out:
:class:`~pipeline.estimate.container.EstimatedSlip` records (time, leg, distance, dx, dy in
{W}).

A planted foot does not move in {W}. For each foot k the body's planar motion is found from
the other planted feet alone (:func:`~pipeline.estimate.odometry.leg_odometry` with k left
out of the anchors: the 2-D Procrustes fit of their {H} positions onto where they stand),
and foot k's world position during its stance is p_k = R(yaw) u_k + t. A slip is a run of
foot k's own motion in {R} inside its stance (it moved while the others held the body) over
which p_k changed: the distance between its median position over ``HOLD_S`` before the run
and after it. It counts when that distance exceeds the larger of twice the log's ``clear_up_m``
(a foot that moved ``clear_up_m`` left its footfall; the factor covers encoder offsets) and
``K_SLIP`` times the scatter of p_k about its median while the foot rests (the log's own
noise). Nothing here reads a plan.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.estimate.container import EstimatedSlip
from pipeline.estimate.ground import Ground
from pipeline.estimate.motion import runs
from pipeline.estimate.noise import Thresholds
from pipeline.estimate.odometry import leg_odometry

HOLD_S = 0.25
"""Median window before and after a slide, s (the encoder smoothing window)."""
K_SLIP = 5.0
"""A slide counts beyond this many sigma of the foot's resting scatter."""
FLOOR_CLEAR_UP = 2.0
"""... and beyond this many ``clear_up_m`` (6 mm on ATHLETE): an encoder's zero offset moves
a foot's kinematic position by millimetres as its leg's other joints turn in a body shift,
which no noise shows."""
EDGE_FRACTION = 0.1
"""A slide begins (ends) where the foot is this fraction of its distance from its old (new)
place."""


def world_feet_from_others(u_level_m: np.ndarray, support: np.ndarray, ok: np.ndarray,
                           yaw0_rad: float) -> np.ndarray:
    """(N, L, 2) m: each foot's world x, y with the body placed by the other planted feet
    only (module docstring); ``support`` (N, L) the planted feet, ``ok`` (N,) rows with a
    support plane."""
    n, n_legs, _ = u_level_m.shape
    out = np.full((n, n_legs, 2), np.nan)
    for k in range(n_legs):
        others = support.copy()
        others[:, k] = False
        odo = leg_odometry(u_level_m, others, ok & (others.sum(axis=1) >= 2), yaw0_rad)
        c, s = np.cos(odo.yaw_rad), np.sin(odo.yaw_rad)
        u = u_level_m[:, k]
        out[:, k, 0] = c * u[:, 0] - s * u[:, 1] + odo.xy_m[:, 0]
        out[:, k, 1] = s * u[:, 0] + c * u[:, 1] + odo.xy_m[:, 1]
    return out


def find_slips(t_s: np.ndarray, u_level_m: np.ndarray, ground: Ground, moving: np.ndarray,
               ok: np.ndarray, yaw0_rad: float, limits: Thresholds) -> tuple[EstimatedSlip, ...]:
    """Every slide of a planted foot (module docstring). Two passes: a sliding foot also
    moves the body fitted to it, so the feet found sliding in the first pass are left out of
    the others' anchors over their slides in the second."""
    support = ~ground.off
    first = _candidates(t_s, u_level_m, ground, moving, ok, yaw0_rad, limits, support)
    if not first:
        return ()
    clean = support.copy()
    for leg, a, b, _ in _largest_per_overlap(first):
        clean[a:b + 1, leg - 1] = False
    second = _candidates(t_s, u_level_m, ground, moving, ok, yaw0_rad, limits, clean)
    return tuple(sorted((s for *_, s in second), key=lambda s: (s.t_start, s.leg)))


def _largest_per_overlap(found: list[tuple[int, int, int, EstimatedSlip]]
                         ) -> list[tuple[int, int, int, EstimatedSlip]]:
    """Of candidates overlapping in time, the one that moved furthest."""
    keep: list[tuple[int, int, int, EstimatedSlip]] = []
    for c in sorted(found, key=lambda c: -c[3].distance_m):
        if all(c[2] < k[1] or c[1] > k[2] for k in keep):
            keep.append(c)
    return keep


def _merged_runs(own: np.ndarray, gap: int) -> list[tuple[int, int]]:
    """Runs of ``own`` (M,) bool, those fewer than ``gap`` samples apart joined (a foot sliding
    with a body shift can stand still in {R} for a moment)."""
    out: list[tuple[int, int]] = []
    for a, b in runs(own):
        if out and a - out[-1][1] <= gap:
            out[-1] = (out[-1][0], int(b))
        else:
            out.append((int(a), int(b)))
    return out


def _candidates(t_s: np.ndarray, u_level_m: np.ndarray, ground: Ground, moving: np.ndarray,
                ok: np.ndarray, yaw0_rad: float, limits: Thresholds, anchors: np.ndarray
                ) -> list[tuple[int, int, int, EstimatedSlip]]:
    """(leg, first sample, last sample, slip) of every run of a planted foot's own motion
    over which its world position (the body placed by the ``anchors`` (N, L) feet other than
    it) changed by more than its threshold."""
    n = len(t_s)
    dt = float(np.median(np.diff(t_s))) if n > 1 else 1.0
    hold = max(2, round(HOLD_S / dt))
    feet = world_feet_from_others(u_level_m, anchors, ok, yaw0_rad)
    out = []
    for f in ground.footfalls:
        k = f.leg - 1
        a0, b0 = f.start, min(f.end, n - 1)
        if b0 - a0 < 2 * hold:
            continue
        own = moving[a0:b0 + 1, k]
        p = feet[a0:b0 + 1, k]
        rest = ~own & np.isfinite(p).all(axis=1)
        if rest.sum() < 2 * hold:
            continue
        threshold = max(FLOOR_CLEAR_UP * limits.clear_up_m,
                        K_SLIP * _resting_scatter(p, rest, hold))
        for a, b in _merged_runs(own, 2 * hold):
            before = p[max(0, a - hold):a][rest[max(0, a - hold):a]]
            after = p[b + 1:b + 1 + hold][rest[b + 1:b + 1 + hold]]
            if len(before) == 0 or len(after) == 0:
                continue
            p0, p1 = np.median(before, axis=0), np.median(after, axis=0)
            d = p1 - p0
            dist = float(np.hypot(*d))
            if dist > threshold:
                # the slide itself: from where the foot left its place by EDGE_FRACTION of
                # the distance to where it came within that of its new place
                seg = p[a:b + 1]
                gone = np.flatnonzero(np.linalg.norm(seg - p0, axis=1) > EDGE_FRACTION * dist)
                near = np.flatnonzero(np.linalg.norm(seg - p1, axis=1) > EDGE_FRACTION * dist)
                s0 = a0 + a + (int(gone[0]) if gone.size else 0)
                s1 = a0 + a + (int(near[-1]) if near.size else b - a)
                out.append((f.leg, a0 + a, a0 + b, EstimatedSlip(
                    leg=f.leg, t_start=float(t_s[s0]), t_end=float(t_s[max(s1, s0)]),
                    distance_m=dist, dx_m=float(d[0]), dy_m=float(d[1]),
                    threshold_m=float(threshold))))
    return out


def _resting_scatter(p_m: np.ndarray, rest: np.ndarray, hold: int) -> float:
    """The 1-sigma of a median over ``hold`` resting samples of the foot's world position
    (M, 2) m: the robust scatter of the resting samples about a running median, per axis,
    over sqrt(hold) (white noise), the larger axis."""
    q = p_m[rest]
    if len(q) < 3:
        return 0.0
    d = np.diff(q, axis=0)
    sigma = 1.4826 * np.median(np.abs(d - np.median(d, axis=0)), axis=0) / np.sqrt(2.0)
    return float(np.max(sigma)) / np.sqrt(hold) * np.sqrt(2.0)


def level_positions(tilt: Rotation, centres_body_m: np.ndarray) -> np.ndarray:
    """(N, L, 2) m: the wheel centres (N, L, 3) in {R} turned by the body tilts (N,) into
    {H}, horizontal part (the tire bottom lies below the wheel centre)."""
    return np.einsum("nij,nlj->nli", tilt.as_matrix(), centres_body_m)[..., :2]
