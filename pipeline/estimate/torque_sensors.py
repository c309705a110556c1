"""The torque sensors against the model: per-joint bias, broken or mis-scaled sensors.

In: JointState effort (N, J) N m as logged, the estimated torque tau (N, J) N m
(:mod:`pipeline.estimate.statics_pass`), the still samples (N,) bool, the valid samples
(N,) bool, tau_max (J,) N m and the joint names. Out: :class:`SensorCheck`: the bias (J,)
with its standard error, the bias-corrected measured torque and the flagged sensors.

Bias (thesis ch. 7: the indirect torque sensing carries a per-joint offset): the residual
r = effort - tau over the still samples, averaged per still period (the model's own error is
constant over a period, the sensor noise is not), then over periods; its standard error is
the scatter of the period means / sqrt(periods), widened to the 68 % Student-t interval
for the few-period case (with a single period: std / sqrt(samples)), and never below the
white-noise standard error of all still samples.
Flags, on the bias-corrected residual over all valid samples, per joint:
- ``mis-scaled``: the least-squares gain s of effort ~ a + s tau differs from 1 by more
  than ``GAIN_TOL`` and by more than 5 of its standard errors (judged only for joints whose
  modelled torque spans at least ``SCALE_RANGE_FRAC`` of tau_max);
- ``noisy``: the residual's standard deviation (as a fraction of tau_max) exceeds
  ``NOISE_FACTOR`` times the median over all joints and the floor ``NOISE_FLOOR_FRAC``;
- ``stuck``: the effort does not change (std < 1e-9 N m) while the model's torque does.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.stats import t as student_t

from pipeline.estimate.motion import runs

GAIN_TOL = 0.05
SCALE_RANGE_FRAC = 0.05
"""A joint's gain is judged only where its modelled torque spans 5 % of tau_max."""
NOISE_FACTOR = 3.0
NOISE_FLOOR_FRAC = 0.002
MIN_STILL_SAMPLES = 3


@dataclass(frozen=True)
class SensorCheck:
    """bias_nm (J,), sigma_nm (J,), tau_measured_nm (N, J) = effort - bias, flagged: list of
    {joint, reason, detail numbers}, residual_std_nm (J,), gain (J,)."""

    bias_nm: np.ndarray
    sigma_nm: np.ndarray
    tau_measured_nm: np.ndarray
    residual_std_nm: np.ndarray
    gain: np.ndarray
    flagged: list[dict[str, Any]] = field(default_factory=list)


def effort_bias(residual_nm: np.ndarray, still: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bias (J,) and its standard error (J,) from the residuals (N, J) of the still samples
    (module docstring). NaN where there is no still period."""
    n_j = residual_nm.shape[1]
    periods = [(a, b) for a, b in runs(still) if b - a + 1 >= MIN_STILL_SAMPLES]
    if not periods:
        return np.full(n_j, np.nan), np.full(n_j, np.nan)
    means = np.array([np.nanmean(residual_nm[a:b + 1], axis=0) for a, b in periods])
    counts = np.array([b - a + 1 for a, b in periods], dtype=float)
    w = counts / counts.sum()
    bias = w @ means
    if len(periods) >= 2:
        scatter = np.sqrt((w[:, None] * (means - bias) ** 2).sum(axis=0) / (len(periods) - 1))
        # few periods: the scatter itself is uncertain; widen to the 68 % Student-t interval
        sigma = scatter * float(student_t.ppf(0.8413, len(periods) - 1))
    else:
        a, b = periods[0]
        sigma = np.nanstd(residual_nm[a:b + 1], axis=0) / np.sqrt(b - a + 1)
    # the white-noise floor of the mean, whichever is larger
    pooled = np.concatenate([residual_nm[a:b + 1] - m for (a, b), m in zip(periods, means,
                                                                            strict=True)])
    floor = np.nanstd(pooled, axis=0) / np.sqrt(counts.sum())
    return bias, np.maximum(sigma, floor)


def check_sensors(effort_nm: np.ndarray, tau_nm: np.ndarray, still: np.ndarray,
                  valid: np.ndarray, tau_max_nm: np.ndarray, joint_names: tuple[str, ...]
                  ) -> SensorCheck:
    """Bias, corrected torque and flags (module docstring)."""
    use = valid & np.isfinite(tau_nm).all(axis=1) & np.isfinite(effort_nm).all(axis=1)
    residual = np.where(use[:, None], effort_nm - tau_nm, np.nan)
    bias, sigma = effort_bias(residual, still & use)
    measured = effort_nm - np.where(np.isfinite(bias), bias, 0.0)
    n_j = len(joint_names)
    gain = np.full(n_j, np.nan)
    rstd = np.full(n_j, np.nan)
    flagged: list[dict[str, Any]] = []
    if use.sum() >= 3:
        m, tau = measured[use], tau_nm[use]
        tc = tau - tau.mean(axis=0)
        tt = (tc * tc).sum(axis=0)
        gain = np.where(tt > 0, (m * tc).sum(axis=0) / np.maximum(tt, 1e-300), np.nan)
        res = m - tau
        rstd = res.std(axis=0)
        fit_res = m - m.mean(axis=0) - gain * tc
        gain_se = fit_res.std(axis=0) / np.sqrt(np.maximum(tt, 1e-300))
        judged = np.ptp(tau, axis=0) > SCALE_RANGE_FRAC * tau_max_nm
        frac = rstd / tau_max_nm
        median = float(np.median(frac))
        for j, name in enumerate(joint_names):
            if m[:, j].std() < 1e-9 and tau[:, j].std() > 1e-6 * tau_max_nm[j]:
                flagged.append({"joint": name, "reason": "stuck",
                                "effort_nm": float(m[0, j])})
            elif (judged[j] and abs(gain[j] - 1.0) > GAIN_TOL
                  and abs(gain[j] - 1.0) > 5 * gain_se[j]):
                flagged.append({"joint": name, "reason": "mis-scaled", "gain": float(gain[j]),
                                "gain_sigma": float(gain_se[j])})
            elif frac[j] > max(NOISE_FACTOR * median, NOISE_FLOOR_FRAC):
                flagged.append({"joint": name, "reason": "noisy",
                                "residual_std_nm": float(rstd[j]),
                                "median_residual_frac": median})
    return SensorCheck(bias_nm=bias, sigma_nm=sigma, tau_measured_nm=measured,
                       residual_std_nm=rstd, gain=gain, flagged=flagged)
