"""Synthetic sensor streams for tests and benchmarks (not physics: see pipeline.simulate).

In: a duration, rates, a seed and the robot's joint names and leg count (default: ATHLETE's 36
joints and six legs; pass ``Robot.joint_names`` and ``Robot.n_legs`` for another robot).
Out: :class:`SensorStreams` with smooth joint trajectories in radians (0.3 rad amplitude
about zero), a slowly rotating unit IMU quaternion, gyro and
accelerometer signals, and optional calibration Range messages on the default topics.
Header stamps are exact multiples of the sample period from ``t0_ns``; log times lag them by
``latency_ns`` (the recorder's delay).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.logio.streams import ImuStream, JointStateStream, RangeStream, SensorStreams
from pipeline.logio.topics import CORNER_HEIGHTS_TOPIC, TIRE_COMPRESSION_TOPIC
from pipeline.robot.names import default_joint_names

T0_NS_DEFAULT = 1_700_000_000_000_000_000
"""A 2023 epoch in ns: realistic magnitudes for float64 seconds."""


def synthetic_streams(
    duration_s: float = 2.0,
    rate_hz: float = 100.0,
    imu_rate_hz: float | None = 100.0,
    *,
    joint_names: tuple[str, ...] | None = None,
    n_legs: int = 6,
    ranges: bool = True,
    seed: int = 0,
    t0_ns: int = T0_NS_DEFAULT,
    latency_ns: int = 2_000_000,
    imu_offset_ns: int = 0,
) -> SensorStreams:
    """Smooth synthetic streams.

    Args:
        duration_s: length, s. rate_hz: joint-state rate. imu_rate_hz: IMU rate, None = no IMU.
        joint_names: the joints, in the robot's order (default: ATHLETE's 36 names).
        n_legs: legs of the robot (one corner laser and one tire sensor each).
        ranges: add ``n_legs`` corner-height and tire-compression messages at the start.
        seed: random phases. t0_ns: first header stamp. latency_ns: log time minus stamp.
        imu_offset_ns: added to IMU header stamps (an IMU clock running ahead).

    Joint k follows q_k(t) = 0.3·sin(2π·f_k·t + φ_k) rad with f_k in [0.05, 0.5] Hz;
    velocity is its exact derivative and effort 100·q_k N·m. The IMU attitude is a rotation
    about z at 0.05 rad/s combined with ±2° roll sway.
    """
    names = default_joint_names() if joint_names is None else tuple(joint_names)
    rng = np.random.default_rng(seed)
    n = round(duration_s * rate_hz)
    period = round(1e9 / rate_hz)
    stamp = t0_ns + np.arange(n, dtype=np.int64) * period
    ts = (stamp - t0_ns) * 1e-9
    freq = rng.uniform(0.05, 0.5, len(names))
    phase = rng.uniform(0, 2 * np.pi, len(names))
    arg = 2 * np.pi * freq[None, :] * ts[:, None] + phase[None, :]
    q = 0.3 * np.sin(arg)
    qd = 0.3 * 2 * np.pi * freq[None, :] * np.cos(arg)
    js = JointStateStream(stamp, stamp + latency_ns, names, q, qd, 100.0 * q)
    imu = None
    if imu_rate_hz is not None:
        m = round(duration_s * imu_rate_hz)
        istamp = t0_ns + np.arange(m, dtype=np.int64) * round(1e9 / imu_rate_hz)
        ti = (istamp - t0_ns) * 1e-9
        roll = np.deg2rad(2.0) * np.sin(2 * np.pi * 0.2 * ti)
        yaw = 0.05 * ti
        rot = Rotation.from_euler("zx", np.column_stack([yaw, roll]))
        gyro = np.column_stack([np.deg2rad(2.0) * 2 * np.pi * 0.2 * np.cos(2 * np.pi * 0.2 * ti),
                                np.zeros(m), np.full(m, 0.05)])
        accel = rot.inv().apply(np.tile([0.0, 0.0, 9.80665], (m, 1)))
        imu = ImuStream(istamp + imu_offset_ns, istamp + latency_ns, rot.as_quat(), gyro, accel)
    rs: tuple[RangeStream, ...] = ()
    if ranges:
        k = np.arange(n_legs, dtype=np.int64)
        rstamp = t0_ns + 10_000_000 * k
        heights = (1.9 + 0.01 * k).astype(np.float64)
        compressions = (0.02 + 0.001 * k).astype(np.float64)
        rs = (
            RangeStream(CORNER_HEIGHTS_TOPIC, rstamp, rstamp + latency_ns,
                        tuple(f"corner_{i + 1}" for i in range(n_legs)), heights),
            RangeStream(TIRE_COMPRESSION_TOPIC, rstamp, rstamp + latency_ns,
                        tuple(f"tire_{i + 1}" for i in range(n_legs)), compressions),
        )
    return SensorStreams(js, imu, rs)
