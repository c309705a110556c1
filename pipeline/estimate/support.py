"""The support plane of the planted feet and every foot's clearance over it, from encoders.

In: wheel centres of every foot in {R}, (N, L, 3) m (forward kinematics at the identity base
pose; on uneven ground each planted foot's centre lowered by its footfall's ground height,
:func:`pipeline.estimate.ground.flattened`), which feet are off the support (N, L) bool
(:mod:`pipeline.estimate.ground`) and the wheel radius r (m). Out: :class:`Support`: which
feet define the plane, the plane in {R}, the pre-sag body tilt and height, and every foot's
clearance (N, L) m -- the lift height h_i of thesis eq. 2.10.

On flat ground the tire bottoms of the planted feet lie on the ground before sag, so their
wheel centres lie on a plane at height r above it (the contact point is the wheel centre
minus r along world z); lowered by their ground heights, the planted feet of uneven ground do
too. The plane z = a x + b y + c fitted in {R} through them fixes the body's roll, pitch and
height above the ground from kinematics alone; the clearance of foot i is its wheel centre's
distance above that plane, h_i = (z_i - a x_i - b y_i - c) / sqrt(1 + a^2 + b^2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.estimate.motion import runs
from pipeline.estimate.noise import Thresholds
from pipeline.statics.pseudoinverse import MIN_LOADED_FEET

CLEAR_UP_M = 0.003
"""A foot raised more than this above its ground has left it (encoder noise on clearance is
~0.03 mm at 0.01 deg)."""
HOVER_MAX_M = 0.03
HOVER_MIN_S = 0.5


@dataclass(frozen=True)
class Support:
    """Support of N samples (L feet), all in {R} unless said.

    support : (N, L) bool, feet defining the plane (planted, not in a swing phase).
    plane : (N, 3) coefficients (a, b, c) of z = a x + b y + c through the planted wheel
        centres, {R}, m. normal_body : (N, 3) unit upward normal of the ground in {R}.
    height_m : (N,) height of the {R} origin above the ground along the normal, m.
    clearance_m : (N, L) tire-bottom clearance over the ground before sag, m (~0 planted).
    ok : (N,) bool, at least three non-collinear planted feet.
    residual_m : (N,) largest distance of a planted wheel centre from the plane, m (more
        than encoder noise: the planted feet are not coplanar, the ground is uneven).
    """

    support: np.ndarray
    plane: np.ndarray
    normal_body: np.ndarray
    height_m: np.ndarray
    clearance_m: np.ndarray
    ok: np.ndarray
    residual_m: np.ndarray


def _plane_from_sums(sums: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Solve the 3x3 normal equations of z = a x + b y + c from the weighted sums
    (w, wx, wy, wxx, wxy, wyy, wz, wxz, wyz), each (N,), by the explicit inverse (batched
    3x3 solves of tiny matrices are an order of magnitude slower)."""
    s0, sx, sy, sxx, sxy, syy, sz, sxz, syz = sums
    # A = [[sxx, sxy, sx], [sxy, syy, sy], [sx, sy, s0]], rhs = [sxz, syz, sz]
    c00 = syy * s0 - sy * sy
    c01 = sy * sx - sxy * s0
    c02 = sxy * sy - syy * sx
    c11 = sxx * s0 - sx * sx
    c12 = sxy * sx - sxx * sy
    c22 = sxx * syy - sxy * sxy
    det = sxx * c00 + sxy * c01 + sx * c02
    scale = (sxx + syy + s0) ** 3
    ok = (s0 >= MIN_LOADED_FEET - 0.5) & (np.abs(det) > 1e-10 * np.maximum(scale, 1e-300))
    inv = 1.0 / np.where(ok, det, 1.0)
    a = (c00 * sxz + c01 * syz + c02 * sz) * inv
    b = (c01 * sxz + c11 * syz + c12 * sz) * inv
    c = (c02 * sxz + c12 * syz + c22 * sz) * inv
    coef = np.stack([a, b, c], axis=1)
    return np.where(ok[:, None], coef, 0.0), ok


def _plane_terms(centres_m: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per-foot terms (1, x, y, xx, xy, yy, z, xz, yz), each (N, L)."""
    x, y, z = centres_m[..., 0], centres_m[..., 1], centres_m[..., 2]
    return np.ones_like(x), x, y, x * x, x * y, y * y, z, x * z, y * z


def fit_plane(centres_m: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weighted least-squares plane z = a x + b y + c through (N, L, 3) points with (N, L)
    weights (0/1; a bool (L,) row is taken for every sample). Returns (N, 3) coefficients and
    (N,) ok (>= 3 points, not collinear)."""
    if weights.dtype != bool:
        w = np.broadcast_to(weights, centres_m.shape[:2]).astype(float)
        return _plane_from_sums(tuple((w * term).sum(axis=1)
                                      for term in _plane_terms(centres_m)))
    if weights.ndim == 1:  # one set of feet for every sample: sum over those feet only
        pts = centres_m[:, np.flatnonzero(weights)]  # (the same sums: the others add 0)
        x, y, z = pts[..., 0], pts[..., 1], pts[..., 2]
        return _plane_from_sums((np.full(len(pts), float(weights.sum())), x.sum(axis=1),
                                 y.sum(axis=1), (x * x).sum(axis=1), (x * y).sum(axis=1),
                                 (y * y).sum(axis=1), z.sum(axis=1), (x * z).sum(axis=1),
                                 (y * z).sum(axis=1)))
    # 0/1 weights: w (x x) == (w x) x exactly, so the products are shared (fewer passes)
    w = np.broadcast_to(weights, centres_m.shape[:2]).astype(float)
    x, y, z = centres_m[..., 0], centres_m[..., 1], centres_m[..., 2]
    wx, wy = w * x, w * y
    return _plane_from_sums((w.sum(axis=1), wx.sum(axis=1), wy.sum(axis=1),
                             (wx * x).sum(axis=1), (wx * y).sum(axis=1), (wy * y).sum(axis=1),
                             (w * z).sum(axis=1), (wx * z).sum(axis=1), (wy * z).sum(axis=1)))


def clearance(centres_m: np.ndarray, plane: np.ndarray) -> np.ndarray:
    """(N, L) distance of every wheel centre above the plane (N, 3) along its normal, m."""
    a, b, c = plane[:, 0:1], plane[:, 1:2], plane[:, 2:3]
    s = np.sqrt(1.0 + a * a + b * b)
    return (centres_m[..., 2] - a * centres_m[..., 0] - b * centres_m[..., 1] - c) / s


def support_plane(centres_m: np.ndarray, off: np.ndarray, wheel_radius_m: float) -> Support:
    """The support of the feet not in a swing phase (``off`` (N, L) bool)."""
    support = ~off
    plane, ok = fit_plane(centres_m, support)
    a, b, c = plane[:, 0], plane[:, 1], plane[:, 2]
    s = np.sqrt(1.0 + a * a + b * b)
    normal = np.stack([-a, -b, np.ones_like(a)], axis=1) / s[:, None]
    h = clearance(centres_m, plane)
    resid = np.where(support, np.abs(h), 0.0).max(axis=1)
    return Support(support=support, plane=plane, normal_body=normal,
                   height_m=-c / s + wheel_radius_m, clearance_m=h, ok=ok, residual_m=resid)


def hovering_feet(t_s: np.ndarray, off: np.ndarray, clearance_m: np.ndarray,
                  moving: np.ndarray, limits: Thresholds | None = None
                  ) -> list[tuple[int, float, float, float]]:
    """Feet at rest off the support but close above their ground: (leg 1-based, t_start,
    t_end, median clearance m) for every stretch of at least ``HOVER_MIN_S`` with the foot
    not moving and CLEAR_UP_M < clearance < ``HOVER_MAX_M``: a foot raised a few mm and held
    there (it never came down: in the air, unloaded), worth a word in the warnings.
    ``limits``: the log's thresholds (:mod:`pipeline.estimate.noise`; ``clear_up_m`` in place
    of ``CLEAR_UP_M`` when given)."""
    out = []
    clear_up = CLEAR_UP_M if limits is None else max(CLEAR_UP_M, limits.clear_up_m)
    near = off & ~moving & (clearance_m > clear_up) & (clearance_m < HOVER_MAX_M)
    for k in range(off.shape[1]):
        for a, b in runs(near[:, k]):
            if t_s[b] - t_s[a] >= HOVER_MIN_S:
                out.append((k + 1, float(t_s[a]), float(t_s[b]),
                            float(np.median(clearance_m[a:b + 1, k]))))
    return out
