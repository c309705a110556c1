"""What the log shows of its own sensors, and the estimator's thresholds derived from it.

In: the joint-state times t (N,) s, the encoder angles q (N, J) rad as logged (robot order),
optionally the gyro (N, 3) rad/s, a :class:`~pipeline.robot.model.Robot` and the typical
pose (the median angles). Out: :class:`LogNoise` (computed once per log, handed to the
stages, recorded in ``estimate.json``) with its :class:`Thresholds`.

Measured, per joint j (nothing from a simulator):
  rate           f = 1 / median(dt), Hz.
  noise          sigma_j = 1.4826 median|d2 q_j| / sqrt(6) (second differences of a slowly
                 varying signal are white-noise dominated; robust to the moves).
  resolution     Delta_j = the encoder quantum: the smallest nonzero step |dq_j|, accepted when
                 nearly every step is an integer multiple of it (else 0: no visible grid).
Propagated to the feet through the leg Jacobian J_l = d p_l / d q (m/rad, {R}, at the typical
pose; the robot's size enters here):
  white          s_l = sqrt(sum_j (J_lj sigma_j)^2) per axis (N(0, sigma) per sample);
  quantisation   b_l = sum_j |J_lj| Delta_j / 2 per axis: the worst-case constant error of a
                 still joint (a quantised reading does not average out while nothing moves).
The estimator's filters (:mod:`~pipeline.estimate.smoothing`, Savitzky-Golay, at the log's
rate) pass white noise with gain g0 = ||h0|| (positions) and g1 = ||h1 * h0|| (speeds, 1/s),
and a one-tick step of a joint as a speed pulse of at most |J| Delta max|h1 * h0 * u| (u the
unit step). Derived noise (``derived`` in the record):
  clearance_sigma_m   sigma_h = sqrt(2) g0 max_l s_lz (a foot against the plane of the others)
  clearance_bound_m   b_h = 2 max_l b_lz (its own and the plane's quantisation error)
  speed_sigma_m_s     sigma_v = g1 max_l |s_l| (the 3-D foot speed of white noise)
  tick_speed_m_s      v_tick = max_lj |J_lj| Delta_j max|h1 * h0 * u|
Thresholds (each the larger of the noise bound and a floor from the robot's size, so a log
quieter than the floor changes nothing; floors are fractions of the support radius R_s, the
median horizontal distance of the wheel centres from the body centre, 1.62 m on ATHLETE):
  clear_down_m   max(K_CLEAR sigma_h + b_h, 6.2e-4 R_s)         a foot back on the ground
  clear_up_m     max(3 clear_down_m, 1.85e-3 R_s)               a foot off the support
  plane_tol_m    max(K_CLEAR sigma_h + b_h, 6.2e-4 R_s)         planted feet coplanar
  lowest_tol_m   2 plane_tol_m                                  a foot on a candidate plane
  coarse_exclude_m  max(3 clear_up_m, 6.2e-3 R_s)               first-pass plane exclusion
  speed_on_m_s   max(K_SPEED sigma_v + 2 v_tick, 9.3e-3 R_s / s) a foot moving in {R}
  speed_off_m_s  max(1.5 sigma_v + v_tick, 3.1e-3 R_s / s)      ... until slower than this
  shift_window_s the shortest of ``SHIFT_WINDOWS_S`` whose sigma_v', v_tick' (the same
                 gains for the slope over that window) keep K_SPEED sigma_v' + 2 v_tick' below
                 the speed floor: body shifts are slow and move every foot, so a longer
                 window finds them in noise the own moves' short window cannot see through
  shift_on_m_s   max(K_SPEED sigma_v' + 2 v_tick', speed floor)    a foot moving with the body
  shift_off_m_s  max(2 sigma_v' + v_tick' / L, 1.2e-3 R_s / s)    mean foot speed of a shift
  still_span_rad (J,)  max(K_STILL sigma_j, 2 Delta_j, 2e-4 rad)   the still test's range
The floors equal the constants these thresholds had before (tuned on 0.01 deg encoders, 50 Hz):
below them a clearance or a speed does not matter to the statics (eq. 2.10 weighs a partly
lifted foot by its clearance anyway). K_CLEAR = 5, K_SPEED = 4: per-sample false alarms of
Gaussian noise below 1e-6.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.signal import savgol_coeffs

from pipeline.estimate.smoothing import (
    POLYORDER,
    SMOOTH_WINDOW_S,
    window_samples,
)
from pipeline.fileio.jsonsafe import json_safe
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot

SPEED_WINDOW_S = 0.3
"""Window of the local cubic fit whose slope is the foot speed, s (motion.py uses it)."""
K_CLEAR = 5.0
K_SPEED = 4.0
K_STILL = 10.0
"""Still test: a window's range of white noise is ~4-6 sigma."""
QUANTUM_MATCH = 0.9
"""An encoder grid is accepted when this fraction of the nonzero steps are multiples of it."""
REFERENCE_RADIUS_M = 1.62
"""ATHLETE's support radius in its driving pose, m: the floors below are scaled by R_s / this."""
FLOOR = {
    "clear_down_m": 0.001, "clear_up_m": 0.003, "plane_tol_m": 0.001,
    "coarse_exclude_m": 0.010, "speed_on_m_s": 0.015, "speed_off_m_s": 0.005,
    "shift_off_m_s": 0.002,
}
"""Floors on a robot of ``REFERENCE_RADIUS_M`` (m, m/s), scaled by R_s / REFERENCE_RADIUS_M."""
SHIFT_WINDOWS_S = (0.3, 0.45, 0.6, 0.8, 1.0, 1.25, 1.5)
"""Candidate windows of the body-shift speed test: the shortest whose noise stays below the
speed floor is used (a shift moves every foot slowly: 25 mm/s on ATHLETE's first steps)."""
STILL_FLOOR_RAD = 2e-4
"""Smallest still-test range, rad (an encoder whose noise is below its resolution)."""


@dataclass(frozen=True)
class Thresholds:
    """The estimator's thresholds (module docstring for each formula): m, m/s, rad."""

    clear_up_m: float
    clear_down_m: float
    plane_tol_m: float
    lowest_tol_m: float
    coarse_exclude_m: float
    speed_on_m_s: float
    speed_off_m_s: float
    shift_window_s: float
    shift_on_m_s: float
    shift_off_m_s: float
    still_span_rad: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return json_safe(dict(self.__dict__))


DEFAULT_THRESHOLDS = Thresholds(
    clear_up_m=0.003, clear_down_m=0.001, plane_tol_m=1e-3, lowest_tol_m=0.002,
    coarse_exclude_m=0.010, speed_on_m_s=0.015, speed_off_m_s=0.005, shift_window_s=0.3,
    shift_on_m_s=0.015, shift_off_m_s=0.002)
"""The floors on ATHLETE (R_s = 2.6 m): what a stage uses when no LogNoise is handed to it."""


@dataclass(frozen=True)
class LogNoise:
    """The log's sensors as measured and what follows (module docstring).

    rate_hz : joint-state rate. joint_sigma_rad (J,): white encoder noise. joint_quantum_rad
    (J,): encoder resolution (0: none seen). foot_sigma_m (L, 3): white noise of each wheel
    centre in {R}. foot_quant_bound_m (L, 3): worst-case quantisation error. support_radius_m:
    R_s. derived: the noise levels of the module docstring. thresholds: :class:`Thresholds`.
    gyro_sigma_rad_s (3,) or None, gyro_quantum_rad_s or None.
    """

    rate_hz: float
    joint_sigma_rad: np.ndarray
    joint_quantum_rad: np.ndarray
    foot_sigma_m: np.ndarray
    foot_quant_bound_m: np.ndarray
    support_radius_m: float
    derived: dict[str, float]
    thresholds: Thresholds
    gyro_sigma_rad_s: np.ndarray | None = None
    gyro_quantum_rad_s: float | None = None

    def to_dict(self, joint_names: tuple[str, ...] = ()) -> dict[str, Any]:
        """JSON-safe record for ``estimate.json`` (degrees beside radians for people)."""
        names = list(joint_names) or [str(j) for j in range(self.joint_sigma_rad.size)]
        return json_safe({
            "rate_hz": self.rate_hz,
            "joints": [{"joint": n, "sigma_rad": s, "quantum_rad": d,
                        "sigma_deg": float(np.degrees(s)), "quantum_deg": float(np.degrees(d))}
                       for n, s, d in zip(names, self.joint_sigma_rad, self.joint_quantum_rad,
                                          strict=True)],
            "foot_sigma_m": self.foot_sigma_m, "foot_quant_bound_m": self.foot_quant_bound_m,
            "support_radius_m": self.support_radius_m, "derived": self.derived,
            "gyro_sigma_rad_s": self.gyro_sigma_rad_s,
            "gyro_quantum_rad_s": self.gyro_quantum_rad_s,
            "thresholds": self.thresholds.to_dict(),
            "floors_at_reference_radius": FLOOR, "reference_radius_m": REFERENCE_RADIUS_M,
            "formulas": "see pipeline/estimate/noise.py: sigma from second differences, "
                        "quantum from the smallest step, propagated through the leg Jacobian "
                        "and the smoothing filters; thresholds = max(noise bound, size floor)",
        })


def noise_sigma(x: np.ndarray) -> np.ndarray:
    """Robust white-noise std of each column of ``x`` (N, K) from its second differences,
    1.4826 median|d2 x| / sqrt(6); NaN samples ignored, NaN with fewer than 3 samples."""
    d2 = np.diff(np.asarray(x, dtype=float), n=2, axis=0)
    with np.errstate(all="ignore"):
        med = np.nanmedian(np.abs(d2), axis=0) if len(d2) else np.full(x.shape[1], np.nan)
    return np.asarray(1.4826 * med / np.sqrt(6.0), dtype=float)


def quantum(x: np.ndarray) -> np.ndarray:
    """(K,) resolution of each column of ``x`` (N, K): the smallest nonzero step, kept when
    at least ``QUANTUM_MATCH`` of the nonzero steps are integer multiples of it (to 2 %);
    0 where no grid is visible."""
    d = np.abs(np.diff(np.asarray(x, dtype=float), axis=0))
    out = np.zeros(d.shape[1])
    for k in range(d.shape[1]):  # one pass per column
        col = d[:, k]
        col = col[np.isfinite(col)]
        scale = float(np.max(col)) if col.size else 0.0
        nz = col[col > 1e-12 * max(scale, 1.0)]
        if nz.size < 3:
            continue
        step = float(nz.min())
        ratio = nz / step
        if np.mean(np.abs(ratio - np.round(ratio)) < 0.02) >= QUANTUM_MATCH:
            out[k] = step
    return out


def filter_gains(t_s: np.ndarray, speed_window_s: float = SPEED_WINDOW_S
                 ) -> tuple[float, float, float]:
    """(g0, g1 in 1/s, step1 in 1/s): the white-noise gains of the position smoothing and of
    the speed (slope of the smoothed positions), and the peak speed response to a unit step,
    for the filters :mod:`~pipeline.estimate.smoothing` applies at this rate."""
    dt = float(np.median(np.diff(t_s))) if t_s.size > 1 else 1.0
    n0 = window_samples(t_s, SMOOTH_WINDOW_S)
    n1 = window_samples(t_s, speed_window_s)
    h0 = savgol_coeffs(n0, POLYORDER) if n0 > POLYORDER + 1 else np.ones(1)
    h1 = (savgol_coeffs(n1, POLYORDER, deriv=1, delta=dt) if n1 > POLYORDER + 1
          else np.array([0.5, 0.0, -0.5]) / dt)
    h = np.convolve(h1, h0)
    return (float(np.linalg.norm(h0)), float(np.linalg.norm(h)),
            float(np.max(np.abs(np.cumsum(h)))))


def foot_jacobian(robot: Robot, q_typical_rad: np.ndarray) -> np.ndarray:
    """(L, 3, n) d wheel-centre / d q_leg in {R} at the typical angles (J,), m/rad."""
    ident = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    kin = leg_kinematics(robot, ident, q_typical_rad[None, :], jacobians=True, gravity=False)
    assert kin.jacobian is not None
    return np.asarray(kin.jacobian[0])


def measure_noise(t_s: np.ndarray, q_rad: np.ndarray, robot: Robot,
                  gyro_rad_s: np.ndarray | None = None) -> LogNoise:
    """The log's noise, resolution, rate and the derived thresholds (module docstring);
    ``q_rad`` (N, J) in robot joint order, NaN where unknown."""
    t = np.asarray(t_s, dtype=float)
    q = np.asarray(q_rad, dtype=float)
    dt = float(np.median(np.diff(t)))
    sigma = np.nan_to_num(noise_sigma(q), nan=0.0)
    delta = quantum(q)
    q_typ = np.nan_to_num(np.nanmedian(q, axis=0), nan=0.0)
    jac = np.abs(foot_jacobian(robot, q_typ))  # (L, 3, n)
    n_l, n = robot.n_legs, robot.joints_per_leg
    sig_l, del_l = sigma.reshape(n_l, n), delta.reshape(n_l, n)
    foot_sigma = np.sqrt(np.einsum("lkj,lj->lk", jac ** 2, sig_l ** 2))
    foot_bound = np.einsum("lkj,lj->lk", jac, del_l) / 2.0
    ident = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    centres = leg_kinematics(robot, ident, q_typ[None, :], jacobians=False,
                             gravity=False).foot_world_m[0]
    r_s = float(np.median(np.linalg.norm(centres[:, :2], axis=1)))
    g0, g1, step1 = filter_gains(t)
    sig_h = float(np.sqrt(2.0) * g0 * foot_sigma[:, 2].max())
    b_h = float(2.0 * foot_bound[:, 2].max())
    sig_v = float(g1 * np.linalg.norm(foot_sigma, axis=1).max())
    v_tick = float((jac * del_l[:, None, :]).max() * step1)
    fl = {k: v * r_s / REFERENCE_RADIUS_M for k, v in FLOOR.items()}
    shift_window, sig_vs, v_ticks = SPEED_WINDOW_S, sig_v, v_tick
    for w in SHIFT_WINDOWS_S:  # the shortest shift window whose noise is below the floor
        _, g1w, step1w = filter_gains(t, w)
        shift_window = w
        sig_vs = float(g1w * np.linalg.norm(foot_sigma, axis=1).max())
        v_ticks = float((jac * del_l[:, None, :]).max() * step1w)
        if K_SPEED * sig_vs + 2.0 * v_ticks <= fl["speed_on_m_s"]:
            break
    clear_down = max(K_CLEAR * sig_h + b_h, fl["clear_down_m"])
    clear_up = max(3.0 * clear_down, fl["clear_up_m"])
    plane_tol = max(K_CLEAR * sig_h + b_h, fl["plane_tol_m"])
    lever = float(np.linalg.norm(centres[:, :2] - centres[:, :2].mean(axis=0), axis=1).mean())
    thr = Thresholds(
        clear_up_m=clear_up, clear_down_m=clear_down, plane_tol_m=plane_tol,
        lowest_tol_m=2.0 * plane_tol,
        coarse_exclude_m=max(3.0 * clear_up, fl["coarse_exclude_m"]),
        speed_on_m_s=max(K_SPEED * sig_v + 2.0 * v_tick, fl["speed_on_m_s"]),
        speed_off_m_s=max(1.5 * sig_v + v_tick, fl["speed_off_m_s"]),
        shift_window_s=shift_window,
        shift_on_m_s=max(K_SPEED * sig_vs + 2.0 * v_ticks, fl["speed_on_m_s"]),
        shift_off_m_s=max(2.0 * sig_vs + v_ticks / n_l, fl["shift_off_m_s"]),
        still_span_rad=np.maximum(np.maximum(K_STILL * sigma, 2.0 * delta), STILL_FLOOR_RAD),
    )
    g_sigma = g_quant = None
    if gyro_rad_s is not None and np.isfinite(gyro_rad_s).all(axis=1).sum() >= 3:
        g = np.asarray(gyro_rad_s, dtype=float)
        g = g[np.isfinite(g).all(axis=1)]
        g_sigma = noise_sigma(g)
        g_quant = float(quantum(g).max())
    derived = {"clearance_sigma_m": sig_h, "clearance_bound_m": b_h, "speed_sigma_m_s": sig_v,
               "tick_speed_m_s": v_tick, "smoothing_gain": g0, "speed_gain_per_s": g1,
               "support_lever_m": lever}
    return LogNoise(rate_hz=1.0 / dt, joint_sigma_rad=sigma, joint_quantum_rad=delta,
                    foot_sigma_m=foot_sigma, foot_quant_bound_m=foot_bound,
                    support_radius_m=r_s, derived=derived, thresholds=thr,
                    gyro_sigma_rad_s=g_sigma, gyro_quantum_rad_s=g_quant)


def gap_mask(t_s: np.ndarray, gaps: list[tuple[float, float]], offset_s: float = 0.0
             ) -> np.ndarray:
    """(N,) bool: joint-state instants ``t_s`` (s, the log's stamps) strictly inside one of
    a topic's stamp ``gaps`` ((start, end) s on that topic's clock, ``offset_s`` ahead of the
    joint clock): where that sensor said nothing and ingest's interpolation is no reading."""
    t = np.asarray(t_s, dtype=float)
    out = np.zeros(t.shape, dtype=bool)
    for a, b in gaps:
        out |= (t > a - offset_s) & (t < b - offset_s)
    return out
