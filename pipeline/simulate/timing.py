"""Sensor clocks as on a robot: joint states, IMU on its own clock, recorder log time.

In: a run duration (s), a :class:`~pipeline.simulate.config.SimulationConfig` and numpy
Generators. Out: :class:`Clock` objects: the true sample instants ``t_s`` (s since the first
joint-state sample, on the joint-state clock, which is the simulation's time base), the
sensor's ``header_stamp_ns`` and the recorder's ``log_time_ns`` (int64 ns).

Joint states: nominal grid k / joint_rate_hz, sample instants jittered by
N(0, joint_jitter_s) (clipped to +-3 sigma, the first sample exactly at 0); the header stamp
is the instant on the joint-state clock, t0_ns + t. The truth sidecar's ``t`` equals these
stamps in seconds.
IMU: samples on its own crystal. Sample j is taken at true time t_j = t_first + j x period,
with a random phase; it is stamped on the IMU clock,
header_j = t0 + imu_offset_s + (1 + imu_skew_ppm 1e-6) t_j + N(0, imu_jitter_s).
The IMU runs from a little before the first joint state to a little after the last (by
|imu_offset_s| + 2 periods), so its header stamps cover the joint-state span.
Gaps: samples whose nominal instant falls in one of ``joint_gaps_s`` / ``imu_gaps_s`` are
not published (the clocks' random draws are made first, so a gap moves no other instant).
Log time (both): the true instant plus latency_s + Exponential(latency_jitter_s), i.e. the
recorder's clock is the joint-state clock and messages arrive a little late.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.simulate.config import SimulationConfig


@dataclass(frozen=True)
class Clock:
    """Sample times of one sensor. t_s (N,) true instants, s since the run start (joint-state
    clock); header_stamp_ns (N,) int64 sensor clock; log_time_ns (N,) int64 recorder clock."""

    t_s: np.ndarray
    header_stamp_ns: np.ndarray
    log_time_ns: np.ndarray

    def __len__(self) -> int:
        return int(self.t_s.size)


def in_gaps(t_s: np.ndarray, gaps: tuple[tuple[float, float], ...]) -> np.ndarray:
    """(N,) bool: instants ``t_s`` (s since the run start) inside one of the (start,
    duration) ``gaps``."""
    t = np.asarray(t_s, dtype=float)
    out = np.zeros(t.shape, dtype=bool)
    for a, d in gaps:
        out |= (t >= a) & (t < a + d)
    return out


def _to_ns(t0_ns: int, t_s: np.ndarray) -> np.ndarray:
    return t0_ns + np.round(np.asarray(t_s) * 1e9).astype(np.int64)


def _latency_ns(cfg: SimulationConfig, n: int, rng: np.random.Generator) -> np.ndarray:
    extra = rng.exponential(cfg.latency_jitter_s, n) if cfg.latency_jitter_s > 0 else np.zeros(n)
    return np.round((cfg.latency_s + extra) * 1e9).astype(np.int64)


def joint_state_clock(duration_s: float, cfg: SimulationConfig,
                      rng: np.random.Generator) -> Clock:
    """Joint-state samples covering [0, duration_s] (see module docstring)."""
    n = int(np.floor(duration_s * cfg.joint_rate_hz + 1e-9)) + 1
    nominal = np.arange(n) / cfg.joint_rate_hz
    jit = np.clip(rng.normal(0.0, 1.0, n), -3.0, 3.0) * cfg.joint_jitter_s
    jit[0] = 0.0
    header = _to_ns(cfg.t0_ns, nominal + jit)
    t_s = (header - cfg.t0_ns) * 1e-9  # the truth time base is the stamp itself
    log = header + _latency_ns(cfg, n, rng)
    keep = ~in_gaps(nominal, cfg.joint_gaps_s)  # drawn before: a gap moves no other instant
    keep[0] = True
    return Clock(t_s=t_s[keep], header_stamp_ns=header[keep], log_time_ns=log[keep])


def imu_clock(duration_s: float, cfg: SimulationConfig, rng: np.random.Generator) -> Clock:
    """IMU samples around [0, duration_s] on the IMU's own clock (see module docstring)."""
    period = 1.0 / cfg.imu_rate_hz
    margin = abs(cfg.imu_offset_s) + 2 * period
    first = -margin + rng.uniform(0.0, period)
    n = int(np.floor((duration_s + margin - first) / period + 1e-9)) + 1
    t_true = first + np.arange(n) * period
    jit = np.clip(rng.normal(0.0, 1.0, n), -3.0, 3.0) * cfg.imu_jitter_s
    imu_time = cfg.imu_offset_s + (1.0 + cfg.imu_skew_ppm * 1e-6) * t_true + jit
    header = _to_ns(cfg.t0_ns, imu_time)
    log = _to_ns(cfg.t0_ns, t_true) + _latency_ns(cfg, n, rng)
    keep = ~in_gaps(t_true, cfg.imu_gaps_s)
    return Clock(t_s=t_true[keep], header_stamp_ns=header[keep], log_time_ns=log[keep])


def range_clock(windows_s: list[tuple[float, float]], cfg: SimulationConfig, n_sensors: int,
                rng: np.random.Generator, settle_s: float = 0.5) -> tuple[Clock, np.ndarray]:
    """Calibration Range readings while static: in each (start, end) hold window, after
    ``settle_s``, one round of ``n_sensors`` readings every 1 / range_rate_hz, the sensors of
    a round 1 ms apart, stamped on the joint-state clock and recorded with one latency per
    round (one device, one burst: log order = stamp order). Returns the clock and the (K,)
    0-based sensor index of every reading."""
    period = 1.0 / cfg.range_rate_hz
    rounds: list[np.ndarray] = []
    for start, end in windows_s:
        first = start + settle_s
        if end - first <= n_sensors * 1e-3:
            continue
        rounds.append(np.arange(first, end - n_sensors * 1e-3, period))
    t_round = np.concatenate(rounds) if rounds else np.zeros(0)
    t_s = (t_round[:, None] + 1e-3 * np.arange(n_sensors)[None, :]).ravel()
    sensor = np.tile(np.arange(n_sensors), t_round.size)
    header = _to_ns(cfg.t0_ns, t_s)
    latency = np.repeat(_latency_ns(cfg, t_round.size, rng), n_sensors)
    return (Clock(t_s=(header - cfg.t0_ns) * 1e-9, header_stamp_ns=header,
                  log_time_ns=header + latency), sensor)
