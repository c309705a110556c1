"""The ground a walk stood on: level or a slope, and how uneven (thesis §3.3.2, §7.5.4).

In: per sample the planted feet's tire bottoms before sag in {W} (N, L, 3) m, which feet
define the support (N, L) bool, the support plane's residual (N,) m and the log's plane
tolerance (m); for the choice of ground (:func:`slope_choice`) the tilt disagreement between
the kinematic attitude (support plane taken level) and the IMU (N,) rad, the IMU's own noise
threshold (N,) rad, which samples can tell (N,) bool, and where the IMU's mounting came from.
Out: whether the support plane is a slope (:func:`slope_choice`) and the walk's
``terrain`` record (:func:`terrain_record`, JSON-ready, SI: rad and m).

The estimator takes the plane of the planted feet as level unless told (``ground="slope"``)
or shown (``ground="auto"``) that it is inclined. A slope is shown when the planted feet are
coplanar yet the IMU, whose mounting in {R} is known (given: a springs file's ``[imu]``, a
calibration, ``--imu-mounting-deg``), sees the body tilted beyond the IMU's own noise at
:data:`AUTO_WHOLE_WALK` of the walk's coplanar samples, and by about the same angle throughout
(the spread of the tilt, its 5-95 % range, less than its median): a slope tilts every stance
of the walk alike; a bump, soft ground, a wrong spring or a slipping foot tilt some stances,
each its own way (a soft patch under two footfalls of a simulated 4-step walk: 82 % of the
samples beyond the noise, spread larger than the median). A mounting measured from the log is
measured on the resting stances of this same walk and absorbs a constant slope (the two
cannot be told apart from one walk), so ``auto`` keeps the ground level then, and says so.
For the same reason a given mounting that is wrong by some angle reads as a slope of that
angle (a parallel chassis on a slope and a tilted IMU on level ground give the same log): the
record's ``reason`` says so, and ``flat`` keeps the ground level whatever the IMU sees.

The ground plane in {W}: per sample the least-squares plane z = a x + b y + c through the
supporting tire bottoms (:func:`support_gradients`); the walk's gradient is the median over
the samples with a support, its slope atan(|(a, b)|) and its uphill heading atan2(b, a)
(from +x of {W}, the direction the ground rises fastest, as ``swaylab predict
--slope-heading-deg`` takes it).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

GROUND_OPTIONS = ("flat", "slope", "auto")
"""``flat``: the support plane is level; ``slope``: it may be inclined, the IMU gives the
tilt where it sees one; ``auto``: a slope when the log shows one (module docstring)."""
AUTO_WHOLE_WALK = 0.95
"""``auto`` reads a slope when the IMU sees the coplanar support tilted at this fraction of
the walk's coplanar samples ("the whole walk", leaving lifts and plants some slack)."""


def support_gradients(contacts_world_m: np.ndarray, support: np.ndarray) -> np.ndarray:
    """(N, 2) gradient (a, b) of the least-squares plane z = a x + b y + c through each
    sample's supporting tire bottoms ``contacts_world_m`` (N, L, 3) {W} m where ``support``
    (N, L) bool; NaN where fewer than three feet or they are collinear."""
    w = support.astype(float)
    x, y, z = (contacts_world_m[..., i] for i in range(3))
    x, y, z = (np.where(support, v, 0.0) for v in (x, y, z))
    n = w.sum(axis=1)
    sx, sy, sz = x.sum(axis=1), y.sum(axis=1), z.sum(axis=1)
    a_mat = np.stack([np.stack([(x * x).sum(1), (x * y).sum(1), sx], -1),
                      np.stack([(x * y).sum(1), (y * y).sum(1), sy], -1),
                      np.stack([sx, sy, n], -1)], axis=1)  # (N, 3, 3) normal equations
    rhs = np.stack([(x * z).sum(1), (y * z).sum(1), sz], -1)
    ok = (n >= 3) & np.isfinite(a_mat).all(axis=(1, 2)) & np.isfinite(rhs).all(axis=1)
    ok &= np.abs(np.linalg.det(np.where(ok[:, None, None], a_mat, np.eye(3)))) > 1e-12
    out = np.full((len(n), 2), np.nan)
    if ok.any():
        sol = np.linalg.solve(a_mat[ok], rhs[ok][:, :, None])[:, :, 0]
        out[ok] = sol[:, :2]
    return out


def slope_choice(option: str, tilt_rad: np.ndarray, own_rad: np.ndarray,
                 eligible: np.ndarray, mounting_source: str) -> tuple[bool, dict[str, Any]]:
    """(read the support as a slope where the IMU sees it tilted, the evidence).

    ``tilt_rad`` (N,): kinematic-vs-IMU tilt disagreement with the support taken level;
    ``own_rad`` (N,): the IMU's own noise threshold; ``eligible`` (N,) bool: valid samples
    with an IMU reading and coplanar planted feet; ``mounting_source``: ``given``, ``log``,
    ``robot`` or ``none`` (:mod:`pipeline.estimate.imu_mounting`). The evidence: the option,
    the fraction of eligible samples tilted beyond the noise, the median tilt, its spread
    (5-95 % range) and the threshold there (rad), the mounting source and a one-line
    ``reason``."""
    if option not in GROUND_OPTIONS:
        raise ValueError(f"ground {option!r}: choose one of {', '.join(GROUND_OPTIONS)}")
    n = int(eligible.sum())
    beyond = eligible & (np.nan_to_num(tilt_rad) > own_rad)
    frac = float(beyond.sum() / n) if n else 0.0
    med = float(np.nanmedian(tilt_rad[eligible])) if n else math.nan
    thr = float(np.median(own_rad[eligible])) if n else math.nan
    p05, p95 = (np.nanpercentile(tilt_rad[eligible], [5.0, 95.0]) if n
                else (math.nan, math.nan))
    spread = float(p95 - p05)
    alike = spread < med
    shown = frac >= AUTO_WHOLE_WALK and alike
    known = mounting_source == "given"
    if option == "flat":
        use, why = False, "flat ground assumed (--ground flat)"
    elif option == "slope" and n == 0:
        use, why = True, ("the ground may be inclined (--ground slope), but no coplanar stance "
                          "has an IMU reading: the support plane is taken as level")
    elif option == "slope":
        use, why = True, "the ground may be inclined (--ground slope)" + (
            "" if known else f"; but the IMU's mounting was measured from this log "
            f"({mounting_source}), which absorbs a constant slope: give the mounting")
    elif n == 0:
        use, why = False, "no coplanar stance with an IMU reading: flat ground assumed"
    elif not known:
        use, why = False, (f"the IMU's mounting was measured from this log ({mounting_source}),"
                           " which absorbs a constant slope: flat ground assumed (give the "
                           "mounting, e.g. a springs file's [imu], to detect a slope)")
    elif frac >= AUTO_WHOLE_WALK and not alike:
        use, why = False, (f"the IMU sees the coplanar support tilted beyond its noise at "
                           f"{100 * frac:.0f} % of the coplanar samples but not alike (spread "
                           f"{math.degrees(spread):.2f} deg over a median of "
                           f"{math.degrees(med):.2f} deg): flat ground, tilted stance by stance "
                           "(uneven or soft ground, wrong springs)")
    elif shown:
        use, why = True, (f"the IMU sees the coplanar support tilted by {math.degrees(med):.2f}"
                          f" deg, beyond its noise at {100 * frac:.0f} % of the walk's coplanar "
                          "samples: a slope (or a given IMU mounting off by that angle: a "
                          "wrong mounting and a slope look alike; --ground flat keeps the "
                          "ground level)")
    else:
        use, why = False, (f"the IMU sees the coplanar support tilted beyond its noise at only "
                           f"{100 * frac:.0f} % of the coplanar samples (a slope tilts at "
                           f"least {100 * AUTO_WHOLE_WALK:.0f} %): flat ground")
    return use, {"ground_option": option, "tilted_fraction": frac, "imu_tilt_rad": med,
                 "imu_tilt_spread_rad": spread,
                 "imu_threshold_rad": thr, "mounting_source": mounting_source,
                 "reason": why}


def terrain_record(contacts_world_m: np.ndarray, support: np.ndarray, ok: np.ndarray,
                   residual_m: np.ndarray, plane_tol_m: float, sloped: bool,
                   evidence: dict[str, Any]) -> dict[str, Any]:
    """The walk's terrain (module docstring): ``ground`` (``slope`` when the support was read
    as inclined and its plane in {W} is tilted beyond the IMU's threshold, else ``flat``),
    ``slope_rad``, ``uphill_heading_rad`` (None on flat ground), ``uneven_samples`` (samples
    whose planted feet are not coplanar within ``plane_tol_m``), ``max_residual_m`` (the
    largest distance of a planted wheel centre from its plane), ``plane_tol_m``, and the
    evidence of :func:`slope_choice`. ``ok`` (N,) bool: samples with a valid support."""
    grad = support_gradients(contacts_world_m, support & ok[:, None])
    fin = np.isfinite(grad).all(axis=1)
    g = np.median(grad[fin], axis=0) if fin.any() else np.array([np.nan, np.nan])
    slope = float(np.arctan(np.hypot(*g)))
    thr = evidence.get("imu_threshold_rad")
    tilted = sloped and math.isfinite(slope) and slope > (thr if isinstance(thr, float)
                                                           and math.isfinite(thr) else 0.0)
    res = np.where(ok, residual_m, np.nan)
    return {**evidence, "ground": "slope" if tilted else "flat",
            "slope_rad": slope if math.isfinite(slope) else None,
            "uphill_heading_rad": float(np.arctan2(g[1], g[0])) if tilted else None,
            "uneven_samples": int(np.sum(res > plane_tol_m)),
            "max_residual_m": float(np.nanmax(res)) if np.isfinite(res).any() else None,
            "plane_tol_m": float(plane_tol_m)}
