"""The support plane of the planted feet and every foot's clearance over it, from encoders.

In: wheel centres of every foot in {R}, (N, L, 3) m (forward kinematics at the identity base
pose), the :class:`~pipeline.estimate.motion.FootMotion` flags and the wheel radius r (m).
Out: :class:`Support`: which feet define the plane, the plane in {R}, the pre-sag body tilt
and height, and every foot's clearance (N, L) m -- the lift height h_i of thesis eq. 2.10.

On flat ground the tire bottoms of the planted feet lie on the ground before sag, so their
wheel centres lie on a plane at height r above it (the contact point is the wheel centre
minus r along world z). The plane z = a x + b y + c fitted in {R} through the planted wheel
centres fixes the body's roll, pitch and height above the ground from kinematics alone; the
clearance of foot i is its wheel centre's distance above that plane,
h_i = (z_i - a x_i - b y_i - c) / sqrt(1 + a^2 + b^2).

Which feet are planted, never from a plan: a foot leaves the support set when its clearance
over the plane of the others exceeds ``clear_up_m`` and rejoins it when below
``clear_down_m`` (hysteresis; thresholds from the log's noise, :mod:`pipeline.estimate.noise`);
the interval is then widened to the whole of the foot's own
motion around those crossings (its lift begins before it is measurably off the ground, its
plant ends after it touches), so the plane is never pulled by a foot that is leaving or
arriving -- a partly loaded foot's load follows from its clearance to a fraction of a mm.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from pipeline.estimate.motion import FootMotion, hysteresis, runs
from pipeline.estimate.noise import DEFAULT_THRESHOLDS, Thresholds
from pipeline.statics.pseudoinverse import MIN_LOADED_FEET

# i17c: the noise thresholds come from the log (pipeline.estimate.noise.Thresholds, passed
# as ``limits``; DEFAULT_THRESHOLDS without one): clear_up_m / clear_down_m (a foot off /
# back on the support), coarse_exclude_m (first pass: feet this far above the plane of the
# others do not define it), lowest_tol_m (a foot within this of a candidate ground plane is
# on it; none may be further below).
MAX_TILT_RAD = float(np.radians(30.0))
"""Candidate ground planes tilted more than this in {R} are not the ground."""
HOVER_MAX_M = 0.03
HOVER_MIN_S = 0.5
IMU_GATE_RAD = float(np.radians(3.0))
"""Candidate ground planes further than this from the IMU's up direction are refused (the
IMU sees the sagged body: soft tires tilt it by up to ~1.5 deg when a foot lifts)."""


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
    weights (0/1). Returns (N, 3) coefficients and (N,) ok (>= 3 points, not collinear)."""
    w = weights.astype(float)
    return _plane_from_sums(tuple((w * term).sum(axis=1) for term in _plane_terms(centres_m)))


def clearance(centres_m: np.ndarray, plane: np.ndarray) -> np.ndarray:
    """(N, L) distance of every wheel centre above the plane (N, 3) along its normal, m."""
    a, b, c = plane[:, 0:1], plane[:, 1:2], plane[:, 2:3]
    s = np.sqrt(1.0 + a * a + b * b)
    return (centres_m[..., 2] - a * centres_m[..., 0] - b * centres_m[..., 1] - c) / s


def leave_one_out_clearance(centres_m: np.ndarray, support: np.ndarray) -> np.ndarray:
    """(N, L): clearance of each foot over the plane of the *other* support feet (NaN where
    those do not define a plane)."""
    n, n_legs, _ = centres_m.shape
    w = support.astype(float)
    terms = [w * term for term in _plane_terms(centres_m)]
    totals = [t.sum(axis=1) for t in terms]
    out = np.full((n, n_legs), np.nan)
    for i in range(n_legs):
        coef, ok = _plane_from_sums(tuple(tot - t[:, i] for tot, t in zip(totals, terms,
                                                                          strict=True)))
        out[:, i] = np.where(ok, clearance(centres_m[:, i:i + 1], coef)[:, 0], np.nan)
    return out


def lowest_plane_clearance(centres_m: np.ndarray, usable: np.ndarray,
                           up_body: np.ndarray | None = None, chunk: int = 32768,
                           limits: Thresholds | None = None) -> np.ndarray:
    """(N, L) clearance over the ground plane that carries the most feet with none below it.

    Every plane through three usable wheel centres (tilted less than ``MAX_TILT_RAD``) is a
    candidate; it must have no usable foot more than ``lowest_tol_m`` below it and, where the
    IMU's up direction in {R} ``up_body`` (N, 3) is known (finite), lie within
    ``IMU_GATE_RAD`` of it (the IMU decides between kinematically possible supports: a body
    tilted on three feet or level on two); the one with the most feet within
    ``lowest_tol_m`` wins (ties: the smaller spread). NaN rows: no candidate (fewer than three
    usable feet, or none that the IMU accepts). Independent of how many feet are in the air.
    """
    n, n_legs, _ = centres_m.shape
    tol = (DEFAULT_THRESHOLDS if limits is None else limits).lowest_tol_m  # i17c
    out = np.full((n, n_legs), np.nan)
    cos_max = np.cos(MAX_TILT_RAD)
    for start in range(0, n, chunk):
        p = centres_m[start:start + chunk]
        use = usable[start:start + chunk]
        m = len(p)
        up = (np.full((m, 3), np.nan) if up_body is None else up_body[start:start + chunk])
        gated = np.isfinite(up).all(axis=1)
        up = np.where(gated[:, None], up, 0.0)
        best = np.full(m, -np.inf)
        for i, j, k in combinations(range(n_legs), 3):
            nrm = np.cross(p[:, j] - p[:, i], p[:, k] - p[:, i])
            nrm *= np.where(nrm[:, 2:3] < 0, -1.0, 1.0)
            size = np.linalg.norm(nrm, axis=1)
            unit = nrm / np.maximum(size, 1e-12)[:, None]
            h = np.einsum("mlk,mk->ml", p - p[:, i:i + 1], unit)
            hu = np.where(use, h, np.inf)
            on = use & (np.abs(h) < tol)
            spread = np.where(on, np.abs(h), 0.0).sum(axis=1)
            score = on.sum(axis=1) - spread / (n_legs * tol + 1e-300) * 0.5
            ok = (use[:, i] & use[:, j] & use[:, k] & (size > 1e-6) & (unit[:, 2] > cos_max)
                  & (hu.min(axis=1) >= -tol) & (score > best)
                  & (~gated | ((unit * up).sum(axis=1) > np.cos(IMU_GATE_RAD))))
            best = np.where(ok, score, best)
            out[start:start + m][ok] = h[ok]
    return out


def _quick_ground(centres_m: np.ndarray, use: np.ndarray, up_body: np.ndarray | None,
                  tol: float = DEFAULT_THRESHOLDS.lowest_tol_m) -> np.ndarray:
    """The common case in one fit: all usable feet but the highest lie on a plane (within
    ``lowest_tol_m``, the highest not below it, the plane within the IMU gate). (N, L)
    clearances over it; NaN rows where that does not hold (the general search decides)."""
    n = centres_m.shape[0]
    h_loo = leave_one_out_clearance(centres_m, use)
    top = np.argmax(np.where(use, np.nan_to_num(h_loo, nan=-np.inf), -np.inf), axis=1)
    rest = use.copy()
    rest[np.arange(n), top] = False
    coef, ok = fit_plane(centres_m, rest)
    h = clearance(centres_m, coef)
    on = np.where(rest, np.abs(h) < tol, True).all(axis=1)
    ok &= on & (h[np.arange(n), top] > -tol) & use.all(axis=1)
    if up_body is not None:
        a, b = coef[:, 0], coef[:, 1]
        normal = np.stack([-a, -b, np.ones(n)], axis=1) / np.sqrt(1 + a * a + b * b)[:, None]
        gated = np.isfinite(up_body).all(axis=1)
        cos = (normal * np.where(gated[:, None], up_body, 0.0)).sum(axis=1)
        ok &= ~gated | (cos > np.cos(IMU_GATE_RAD))
    return np.where(ok[:, None], h, np.nan)


def coarse_clearance(centres_m: np.ndarray, motion: FootMotion,
                     usable: np.ndarray | None = None, up_body: np.ndarray | None = None,
                     limits: Thresholds | None = None) -> np.ndarray:
    """(N, L) clearance of each foot over the plane of the other planted feet: the feet on
    the lowest supporting plane (:func:`lowest_plane_clearance`), minus those moving alone,
    refined twice by leave-one-out fits; robust to any number of feet in the air. NaN
    where no ground plane is found (those feet count as off the support)."""
    lim = DEFAULT_THRESHOLDS if limits is None else limits  # i17c
    use = np.ones(centres_m.shape[:2], dtype=bool) if usable is None else usable
    h0 = _quick_ground(centres_m, use, up_body, lim.lowest_tol_m)
    hard = ~np.isfinite(h0).all(axis=1)
    if hard.any():
        h0[hard] = lowest_plane_clearance(centres_m[hard], use[hard],
                                          None if up_body is None else up_body[hard],
                                          limits=lim)
    support = use & (np.nan_to_num(h0, nan=np.inf) < lim.coarse_exclude_m) & ~motion.solo
    h = leave_one_out_clearance(centres_m, support)
    for _ in range(2):
        support = use & ~(h > lim.coarse_exclude_m) & ~motion.solo
        h = leave_one_out_clearance(centres_m, support)
    return np.where(np.isfinite(h0).all(axis=1, keepdims=True), np.where(np.isfinite(h), h, h0),
                    np.nan)


def swing_phases(coarse_m: np.ndarray, motion: FootMotion,
                 limits: Thresholds | None = None) -> np.ndarray:
    """(N, L) bool: the foot is away from the support set (module docstring).

    Off from the start of the foot's own motion run containing the up-crossing of the
    clearance hysteresis, to the end of the run containing the down-crossing."""
    unknown = ~np.isfinite(coarse_m)
    h = np.where(unknown, 0.0, coarse_m)
    lim = DEFAULT_THRESHOLDS if limits is None else limits  # i17c
    # i17c: a foot at rest below clear_up_m is down (it does not hover in the hysteresis
    # band: encoder zero offsets make a planted foot look a few mm off the others' plane)
    resting = (h < lim.clear_up_m) & ~motion.moving
    up = hysteresis(np.where(resting, -np.inf, h), lim.clear_up_m, lim.clear_down_m)
    off = up.copy()
    for k in range(h.shape[1]):
        own = motion.solo[:, k]
        own_runs = runs(own)
        for a, b in runs(up[:, k]):
            if not motion.moving[a:b + 1, k].any():  # a foot cannot leave without moving
                off[a:b + 1, k] = False
                continue
            lo, hi = a, b
            if own[a]:
                lo = int(own_runs[(own_runs[:, 0] <= a) & (own_runs[:, 1] >= a)][0, 0])
            if own[b]:
                hi = int(own_runs[(own_runs[:, 0] <= b) & (own_runs[:, 1] >= b)][0, 1])
            elif b + 1 < len(own) and own[b + 1]:
                hi = int(own_runs[(own_runs[:, 0] == b + 1)][0, 1])
            off[lo:hi + 1, k] = True
    return off | unknown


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
    """Feet at rest off the support but close above it: (leg 1-based, t_start, t_end, median
    clearance m) for every stretch of at least ``HOVER_MIN_S`` with the foot not moving and
    clear_up_m < clearance < ``HOVER_MAX_M``. On flat ground a foot does not wait a few mm
    above it; such a foot more likely stands on a bump (uneven ground, which the support
    plane does not model: it is then taken as unloaded)."""
    out = []
    up_m = (DEFAULT_THRESHOLDS if limits is None else limits).clear_up_m  # i17c
    near = off & ~moving & (clearance_m > up_m) & (clearance_m < HOVER_MAX_M)
    for k in range(off.shape[1]):
        for a, b in runs(near[:, k]):
            if t_s[b] - t_s[a] >= HOVER_MIN_S:
                out.append((k + 1, float(t_s[a]), float(t_s[b]),
                            float(np.median(clearance_m[a:b + 1, k]))))
    return out
