"""Still periods of a log: where the robot holds a pose (joints and body not moving).

In: joint-state times t (N,) s, joint angles q (N, J) rad, and optionally body rates
gyro (N, 3) rad/s resampled on t (NaN where the IMU is absent). Out: a still mask (N,) bool
and the still periods lasting at least ``min_duration_s`` as :class:`StillPeriod` records.

Used for the torque-sensor bias (the robot is static there, so the quasi-static torque model
holds best: thesis §7.2) and for the holds of a spring-calibration run (thesis §2.5).

Test, per sample, over a centred window of ``window_s``:
  * every joint's position range (max - min over the window) is below ``k_sigma`` times that
    joint's encoder noise (at least ``q_floor_rad``). This is the velocity test integrated over
    the window; logged JointState velocities are not trusted (often absent, zero or filtered).
  * the body rate, averaged over the window with the log's median rate (the gyro bias) removed,
    is below ``k_sigma`` times its noise over the window (at least ``gyro_floor_rad_s``).
Noise levels come from the data: sigma = 1.4826 median|d2x| / sqrt(6) (second differences of
a slowly varying signal are white-noise dominated), so no threshold is tuned to one simulator;
the range threshold is at least two encoder quanta (a still joint near a tick boundary toggles
by one tick) and, in :func:`pipeline.estimate.estimate`, the log's
:class:`~pipeline.estimate.noise.Thresholds` ``still_span_rad``.
The centred window trims half a window off each end of a hold, where the robot settles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import maximum_filter1d, minimum_filter1d, uniform_filter1d

from pipeline.errors import InputValueError
from pipeline.estimate.noise import noise_sigma, quantum

__all__ = ["StillPeriod", "noise_sigma", "periods_from_mask", "still_mask", "still_periods"]

WINDOW_S = 0.5
"""Width of the centred test window, s."""
MIN_DURATION_S = 1.0
"""Shortest still period reported, s."""
K_SIGMA = 10.0
"""Thresholds in units of the measured noise (a window's range of white noise is ~4-6 sigma)."""
Q_FLOOR_RAD = 2e-4
"""Smallest position-range threshold (an encoder whose noise is below its resolution), rad."""
GYRO_FLOOR_RAD_S = 2e-3
"""Smallest body-rate threshold, rad/s (0.11 deg/s)."""


@dataclass(frozen=True)
class StillPeriod:
    """One still period: samples ``start_index`` .. ``end_index - 1``; times in s on ``t``."""

    start_index: int
    end_index: int
    t_start: float
    t_end: float

    @property
    def duration_s(self) -> float:
        """End minus start time, s."""
        return self.t_end - self.t_start


def _window_samples(t: np.ndarray, window_s: float) -> int:
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    if not np.isfinite(dt) or dt <= 0:
        raise InputValueError("still detection needs increasing sample times t")
    return max(3, round(window_s / dt) | 1)


def still_mask(t: np.ndarray, q_rad: np.ndarray, gyro_rad_s: np.ndarray | None = None, *,
               window_s: float = WINDOW_S, k_sigma: float = K_SIGMA,
               q_floor_rad: float = Q_FLOOR_RAD, gyro_floor_rad_s: float = GYRO_FLOOR_RAD_S,
               q_span_rad: np.ndarray | None = None) -> np.ndarray:
    """(N,) bool: samples at which joints and body are still (see module docstring);
    ``q_span_rad`` (J,) the joints' range thresholds when the caller derived them."""
    t = np.asarray(t, dtype=float)
    q = np.asarray(q_rad, dtype=float)
    if q.ndim != 2 or q.shape[0] != t.shape[0]:
        raise InputValueError(f"q must be (N, J) with N = len(t) = {t.size}; got {q.shape}")
    if t.size < 3:
        return np.zeros(t.size, dtype=bool)
    w = _window_samples(t, window_s)
    finite_q = np.where(np.isfinite(q), q, np.nanmedian(q, axis=0))
    span = (maximum_filter1d(finite_q, w, axis=0, mode="nearest")
            - minimum_filter1d(finite_q, w, axis=0, mode="nearest"))
    if q_span_rad is None:
        q_thr = np.maximum(np.maximum(k_sigma * np.nan_to_num(noise_sigma(q), nan=0.0),
                                      2.0 * quantum(q)), q_floor_rad)
    else:
        q_thr = np.asarray(q_span_rad, dtype=float)
    still = (span <= q_thr).all(axis=1)
    if gyro_rad_s is not None:
        g = np.asarray(gyro_rad_s, dtype=float)
        if g.shape != (t.size, 3):
            raise InputValueError(f"gyro must be (N, 3) with N = {t.size}; got {g.shape}")
        have = np.isfinite(g).all(axis=1)
        if have.sum() >= 3:
            bias = np.median(g[have], axis=0)
            gz = np.where(have[:, None], g - bias, 0.0)
            mean = uniform_filter1d(gz, w, axis=0, mode="nearest")
            g_thr = np.maximum(np.maximum(k_sigma * np.nan_to_num(noise_sigma(g[have]), nan=0.0)
                                          / np.sqrt(w), 2.0 * quantum(g[have])),
                               gyro_floor_rad_s)
            still &= ~have | (np.abs(mean) <= g_thr).all(axis=1)
    return np.asarray(still, dtype=bool)


def periods_from_mask(t: np.ndarray, mask: np.ndarray, min_duration_s: float = MIN_DURATION_S
                      ) -> tuple[StillPeriod, ...]:
    """Runs of True in ``mask`` (N,) lasting at least ``min_duration_s`` on the clock ``t``."""
    m = np.asarray(mask, dtype=bool)
    edges = np.diff(np.concatenate(([0], m.astype(np.int8), [0])))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1)
    out = []
    for s, e in zip(starts, ends, strict=True):  # one iteration per period, not per sample
        if t[e - 1] - t[s] >= min_duration_s:
            out.append(StillPeriod(int(s), int(e), float(t[s]), float(t[e - 1])))
    return tuple(out)


def still_periods(t: np.ndarray, q_rad: np.ndarray, gyro_rad_s: np.ndarray | None = None, *,
                  min_duration_s: float = MIN_DURATION_S, window_s: float = WINDOW_S,
                  k_sigma: float = K_SIGMA, q_span_rad: np.ndarray | None = None
                  ) -> tuple[StillPeriod, ...]:
    """Still periods of at least ``min_duration_s`` (see :func:`still_mask`)."""
    mask = still_mask(t, q_rad, gyro_rad_s, window_s=window_s, k_sigma=k_sigma,
                      q_span_rad=q_span_rad)
    return periods_from_mask(np.asarray(t, dtype=float), mask, min_duration_s)
