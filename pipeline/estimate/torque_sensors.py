"""The torque sensors against the model: per-joint bias, broken or mis-scaled sensors.

In: JointState effort (N, J) N m as logged, the estimated torque tau (N, J) N m
(:mod:`pipeline.estimate.statics_pass`), the still samples (N,) bool, the valid samples
(N,) bool, tau_max (J,) N m and the joint names. Out: :class:`SensorCheck`: the bias (J,)
with its standard error, the bias-corrected measured torque and the flagged sensors.

Bias (thesis §7.2: ATHLETE's indirect torque sensing showed biases large enough to make it
unusable without correction): the residual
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
- ``stuck``: the effort does not change (range < 1e-9 N m) while the model's torque does.
:class:`SensorStats` accumulates all of this window by window for long logs.

Default springs: ``mis-scaled`` and ``noisy`` measure the sensor against the model, and a model
with assumed tire springs (the default 4 kgf/mm, not a calibration or a springs file) puts its
own error into the residual: wrong springs load the feet wrongly, so the residual follows the
gait, not the sensor (5 of 36 healthy sensors looked noisy on a sample walk). Those two are then
not judged (``judged=False``, :data:`NOT_JUDGED_DEFAULT_SPRINGS`); ``stuck`` needs no model and
is judged always. The biases are still fitted, against the same model, so the measured
(bias-corrected) torques carry that model's error at the still poses.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.special import stdtrit

from pipeline.estimate.motion import runs

GAIN_TOL = 0.15
"""Smallest gain error flagged. The modelled torque is computed from time-smoothed encoder
angles, so it lags fast swings; a healthy sensor's gain over a walk scatters by up to ~10 %
(0.91 +- 0.016 seen on a simulated walk with exact sensors), so a smaller tolerance names
healthy sensors. A mis-scaled sensor (a wrong gear ratio, a wrong unit) is off by far more."""
SCALE_RANGE_FRAC = 0.05
"""A joint's gain is judged only where its modelled torque spans 5 % of tau_max."""
NOISE_FACTOR = 3.0
NOISE_FLOOR_FRAC = 0.002
MIN_STILL_SAMPLES = 3
NOT_JUDGED_DEFAULT_SPRINGS = "not judged: default springs"
"""What the sensor check says when only ``stuck`` was judged (module docstring)."""
def default_springs_warning(stiffness_text: str = "4 kgf/mm") -> str:
    """The warning an estimate on default springs carries (module docstring); the springs'
    stiffness as ``stiffness_text`` (the robot file's ``[defaults] k_zz``, ATHLETE's 4 kgf/mm)."""
    return (f"default springs ({stiffness_text}, no calibration or springs file): the torque "
            "sensors are not judged (only a stuck sensor is named) and their biases are fitted "
            "against a model with assumed springs, so the measured (bias-corrected) torques "
            "and peaks carry the model's error; pass --springs FILE or calibrate for measured "
            "peaks to trust")


DEFAULT_SPRINGS_WARNING = default_springs_warning()
"""ATHLETE's :func:`default_springs_warning`."""


@dataclass(frozen=True)
class SensorCheck:
    """bias_nm (J,), sigma_nm (J,), tau_measured_nm (N, J) = effort - bias (None when the
    check was built from accumulated statistics), flagged: list of {joint, reason, detail
    numbers}, residual_std_nm (J,), gain (J,); judged: False when the model-based flags were
    not judged (default springs, module docstring)."""

    bias_nm: np.ndarray
    sigma_nm: np.ndarray
    tau_measured_nm: np.ndarray | None
    residual_std_nm: np.ndarray
    gain: np.ndarray
    flagged: list[dict[str, Any]] = field(default_factory=list)
    judged: bool = True


class SensorStats:
    """Running statistics of effort against the modelled torque, fed window by window
    (:meth:`add`), so a log longer than memory gets the same bias, sigma and flags as one
    estimated whole (:meth:`finish`). Sums are taken about a shift (the first batch's
    means) to keep the variances accurate."""

    def __init__(self, n_joints: int) -> None:
        self.n_j = n_joints
        self.means: list[np.ndarray] = []
        self.counts: list[int] = []
        self.within_ss = np.zeros(n_joints)
        self.n = 0
        self.shift_e: np.ndarray | None = None
        self.shift_t = np.zeros(n_joints)
        self.se = np.zeros(n_joints)
        self.st = np.zeros(n_joints)
        self.see = np.zeros(n_joints)
        self.stt = np.zeros(n_joints)
        self.set = np.zeros(n_joints)
        self.e_min = np.full(n_joints, np.inf)
        self.e_max = np.full(n_joints, -np.inf)
        self.t_min = np.full(n_joints, np.inf)
        self.t_max = np.full(n_joints, -np.inf)

    def add(self, effort_nm: np.ndarray, tau_nm: np.ndarray, still: np.ndarray,
            valid: np.ndarray) -> None:
        """Accumulate (N, J) effort and model torque; ``still`` / ``valid`` (N,) bool."""
        use = valid & np.isfinite(tau_nm).all(axis=1) & np.isfinite(effort_nm).all(axis=1)
        resid = effort_nm - tau_nm
        for a, b in runs(still & use):
            if b - a + 1 >= MIN_STILL_SAMPLES:
                seg = resid[a:b + 1]
                m = seg.mean(axis=0)
                self.means.append(m)
                self.counts.append(b - a + 1)
                self.within_ss += ((seg - m) ** 2).sum(axis=0)
        if not use.any():
            return
        e, t = effort_nm[use], tau_nm[use]
        if self.shift_e is None:
            self.shift_e, self.shift_t = e.mean(axis=0), t.mean(axis=0)
        e, t = e - self.shift_e, t - self.shift_t
        self.n += len(e)
        self.se += e.sum(axis=0)
        self.st += t.sum(axis=0)
        self.see += (e * e).sum(axis=0)
        self.stt += (t * t).sum(axis=0)
        self.set += (e * t).sum(axis=0)
        self.e_min, self.e_max = np.minimum(self.e_min, e.min(0)), np.maximum(self.e_max, e.max(0))
        self.t_min, self.t_max = np.minimum(self.t_min, t.min(0)), np.maximum(self.t_max, t.max(0))

    def bias(self) -> tuple[np.ndarray, np.ndarray]:
        """Bias (J,) and its standard error (J,) (module docstring); NaN without a still
        period."""
        if not self.counts:
            return np.full(self.n_j, np.nan), np.full(self.n_j, np.nan)
        means = np.array(self.means)
        counts = np.array(self.counts, dtype=float)
        w = counts / counts.sum()
        bias = w @ means
        floor = np.sqrt(self.within_ss / max(counts.sum() - 1, 1)) / np.sqrt(counts.sum())
        if len(counts) >= 2:
            scatter = np.sqrt((w[:, None] * (means - bias) ** 2).sum(axis=0)
                              / (len(counts) - 1))
            # few periods: the scatter itself is uncertain; widen to the 68 % t interval
            sigma = scatter * float(stdtrit(len(counts) - 1, 0.8413))
        else:
            sigma = floor
        return bias, np.maximum(sigma, floor)

    def finish(self, tau_max_nm: np.ndarray, joint_names: tuple[str, ...],
               judge: bool = True) -> SensorCheck:
        """Bias, sigma, gains and flags of everything added; ``judge=False`` (default
        springs): only ``stuck`` is flagged (module docstring)."""
        bias, sigma = self.bias()
        n_j = self.n_j
        gain = np.full(n_j, np.nan)
        rstd = np.full(n_j, np.nan)
        flagged: list[dict[str, Any]] = []
        if self.n >= 3:
            n = float(self.n)
            me, mt = self.se / n, self.st / n
            var_e = np.maximum(self.see / n - me * me, 0.0)
            var_t = np.maximum(self.stt / n - mt * mt, 0.0)
            cov = self.set / n - me * mt
            gain = np.where(var_t > 0, cov / np.maximum(var_t, 1e-300), np.nan)
            rstd = np.sqrt(np.maximum(var_e + var_t - 2 * cov, 0.0))
            fit_var = np.maximum(var_e - cov * cov / np.maximum(var_t, 1e-300), 0.0)
            gain_se = np.sqrt(fit_var / (n * np.maximum(var_t, 1e-300)))
            judged = (self.t_max - self.t_min) > SCALE_RANGE_FRAC * tau_max_nm
            frac = rstd / tau_max_nm
            median = float(np.median(frac))
            for j, name in enumerate(joint_names):
                if self.e_max[j] - self.e_min[j] < 1e-9 and \
                        self.t_max[j] - self.t_min[j] > 1e-6 * tau_max_nm[j]:
                    flagged.append({"joint": name, "reason": "stuck",
                                    "effort_nm": float(self.e_min[j] + self.shift_e[j])
                                    if self.shift_e is not None else None})
                elif not judge:
                    continue
                elif (judged[j] and abs(gain[j] - 1.0) > GAIN_TOL
                      and abs(gain[j] - 1.0) > 5 * gain_se[j]):
                    flagged.append({"joint": name, "reason": "mis-scaled",
                                    "gain": float(gain[j]), "gain_sigma": float(gain_se[j])})
                elif frac[j] > max(NOISE_FACTOR * median, NOISE_FLOOR_FRAC):
                    flagged.append({"joint": name, "reason": "noisy",
                                    "residual_std_nm": float(rstd[j]),
                                    "median_residual_frac": median})
        return SensorCheck(bias_nm=bias, sigma_nm=sigma, tau_measured_nm=None,
                           residual_std_nm=rstd, gain=gain, flagged=flagged, judged=judge)


def check_sensors(effort_nm: np.ndarray, tau_nm: np.ndarray, still: np.ndarray,
                  valid: np.ndarray, tau_max_nm: np.ndarray, joint_names: tuple[str, ...],
                  judge: bool = True) -> SensorCheck:
    """Bias, corrected torque and flags of whole arrays (module docstring); ``judge=False``
    on default springs."""
    stats = SensorStats(len(joint_names))
    stats.add(effort_nm, tau_nm, still, valid)
    check = stats.finish(tau_max_nm, joint_names, judge=judge)
    measured = effort_nm - np.where(np.isfinite(check.bias_nm), check.bias_nm, 0.0)
    return dataclasses.replace(check, tau_measured_nm=measured)
