"""Leg odometry: x, y and yaw of the body from the planted feet, anchored step by step.

In: every foot's tire-bottom position in the level body frame {H} (the body frame rotated by
the support plane's tilt so that its z axis is the world vertical; its origin the {R}
origin), (N, L, 2) m horizontal components, the support flags (N, L), the rows where the
support defines a plane (N,), and the initial heading yaw0 (rad). Out: yaw (N,) rad and the
{R} origin's world x, y (N, 2) m, plus the world footfall of every planted foot.

A planted foot does not move in {W}: at the first sample the body is placed at x = y = 0
with heading yaw0 and the planted feet's world positions become anchors; at every later
sample the planar rigid motion (yaw, t) that best maps the anchored feet's {H} positions u_i
onto their anchors A_i is the closed-form weighted 2-D Procrustes solution
yaw = atan2(S_xy - S_yx, S_xx + S_yy), t = mean(A) - R(yaw) mean(u), with S the cross-
covariance of the centred point sets. A foot that is set down becomes an anchor at the
position the other anchors give it at that sample; a foot that is lifted stops being one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Odometry:
    """yaw_rad (N,); xy_m (N, 2) world x, y of the {R} origin; footfalls: list of
    (sample, leg 0-based, (2,) world x y of the tire bottom, m) when each foot was anchored."""

    yaw_rad: np.ndarray
    xy_m: np.ndarray
    footfalls: list[tuple[int, int, np.ndarray]]


def procrustes_2d(u_m: np.ndarray, anchors_m: np.ndarray, weights: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Planar rigid fits of (M, L, 2) points onto (L, 2) anchors with (L,) weights (>= 2
    nonzero): yaw (M,) rad and translation (M, 2) m with R(yaw) u + t ~ anchor."""
    w = weights / weights.sum()
    ub = np.einsum("l,mlk->mk", w, u_m)
    ab = w @ anchors_m
    du = u_m - ub[:, None, :]
    da = anchors_m - ab
    sxx = np.einsum("l,ml,l->m", w, du[..., 0], da[:, 0])
    syy = np.einsum("l,ml,l->m", w, du[..., 1], da[:, 1])
    sxy = np.einsum("l,ml,l->m", w, du[..., 0], da[:, 1])
    syx = np.einsum("l,ml,l->m", w, du[..., 1], da[:, 0])
    yaw = np.arctan2(sxy - syx, sxx + syy)
    c, s = np.cos(yaw), np.sin(yaw)
    t = np.stack([ab[0] - (c * ub[:, 0] - s * ub[:, 1]), ab[1] - (s * ub[:, 0] + c * ub[:, 1])],
                 axis=1)
    return yaw, t


def _apply(yaw: float, t: np.ndarray, u: np.ndarray) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * u[..., 0] - s * u[..., 1], s * u[..., 0] + c * u[..., 1]], -1) + t


def leg_odometry(u_m: np.ndarray, support: np.ndarray, ok: np.ndarray, yaw0_rad: float,
                 xy0_m: np.ndarray | None = None) -> Odometry:
    """Yaw and x, y of every sample (module docstring); rows not ``ok`` hold the last pose.
    ``xy0_m`` (2,): the body's x, y at the first sample (default 0, 0)."""
    n, n_legs, _ = u_m.shape
    yaw = np.full(n, np.nan)
    xy = np.full((n, 2), np.nan)
    anchors = np.full((n_legs, 2), np.nan)
    anchored = np.zeros(n_legs, dtype=bool)
    footfalls: list[tuple[int, int, np.ndarray]] = []
    key = np.where(ok[:, None], support, False)
    change = np.r_[True, (key[1:] != key[:-1]).any(axis=1) | (ok[1:] != ok[:-1])]
    starts = np.flatnonzero(change)
    ends = np.r_[starts[1:], n]
    for a, b in zip(starts, ends, strict=True):
        if not ok[a]:
            continue
        feet = key[a]
        anchored &= feet
        if anchored.sum() < 2:  # first support (or lost track): restart at the last pose
            prev = np.flatnonzero(np.isfinite(yaw[:a]))
            y0 = float(yaw[prev[-1]]) if prev.size else yaw0_rad
            t0 = xy[prev[-1]] if prev.size else (np.zeros(2) if xy0_m is None
                                                  else np.asarray(xy0_m, dtype=float))
            anchors[feet] = _apply(y0, t0, u_m[a, feet])
            for leg in np.flatnonzero(feet):
                footfalls.append((int(a), int(leg), anchors[leg].copy()))
            anchored = feet.copy()
        new = feet & ~anchored
        if new.any():
            safe = np.where(anchored[:, None], anchors, 0.0)
            y_a, t_a = procrustes_2d(u_m[a:a + 1], safe, anchored.astype(float))
            anchors[new] = _apply(float(y_a[0]), t_a[0], u_m[a, new])
            for leg in np.flatnonzero(new):
                footfalls.append((int(a), int(leg), anchors[leg].copy()))
            anchored = feet.copy()
        w = anchored.astype(float)
        safe = np.where(anchored[:, None], anchors, 0.0)
        yaw[a:b], xy[a:b] = procrustes_2d(u_m[a:b], safe, w)
    # rows without a support plane hold the last (or first) known pose
    known = np.isfinite(yaw)
    if known.any():
        idx = np.where(known, np.arange(n), -1)
        idx = np.maximum.accumulate(idx)
        first = int(np.flatnonzero(known)[0])
        idx = np.where(idx < 0, first, idx)
        yaw, xy = yaw[idx], xy[idx]
    else:
        yaw, xy = np.full(n, yaw0_rad), np.zeros((n, 2))
    return Odometry(yaw_rad=yaw, xy_m=xy, footfalls=footfalls)
