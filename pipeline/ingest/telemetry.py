"""The output of ingest: :class:`Telemetry` (time-aligned arrays) and :class:`IngestMetadata`.

In: arrays built by :mod:`pipeline.ingest.api`. Out: plain containers, one row per
joint-state sample, consumed by the estimate stage and written by :mod:`pipeline.ingest.export`.

Times: ``t`` is the joint-state header stamp in seconds (float64, the sensor clock, as the
truth sidecar's ``t``); ``stamp_ns`` keeps the exact int64 nanoseconds. IMU values are
resampled onto ``t``; Range series keep their own stamps (s, same clock as their header).
Metadata time ranges (lost / salvaged) are recorder log times in seconds.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pipeline.fileio.jsonsafe import json_safe
from pipeline.ingest.readers.base import TimeRange


@dataclass(frozen=True)
class RangeSeries:
    """One corner's (or tire's) Range readings: t (K,) s, range_m (K,) m, frame_id."""

    frame_id: str
    t: NDArray[np.float64]
    range_m: NDArray[np.float64]


@dataclass(frozen=True)
class Gap:
    """A hole in a topic's header stamps longer than 3 median periods: start/end s."""

    topic: str
    start_s: float
    end_s: float


@dataclass
class IngestMetadata:
    """What was read, from where, and everything that was wrong with it.

    Attributes:
        source: the log path. format: detected format. topics: role -> topic used.
        time_span_s: (first, last) joint-state stamp, s. duration_s.
        message_counts: topic -> messages decoded. rates_hz: topic -> 1 / median period.
        gaps: stamp gaps per topic. imu_clock_offset_s, imu_clock_drift_ppm: estimated clock
            model (joint time = IMU stamp + offset + drift·(IMU stamp − first IMU stamp)),
            None without IMU; imu_clock_offset_applied: whether it was applied (only when
            the correction exceeds 5 ms somewhere in the log).
            dropped: topic -> messages discarded (undecodable, invalid quaternion, non-finite
            range). duplicates / out_of_order / clock_jumps:
            topic -> counts (a duplicate shares a stamp and a joint with a kept message; the
            kept, first-logged one wins, its NaN joints filled from the duplicate).
            merged_partial: topic -> messages that shared a stamp but no joint with another
            and were merged into it (one publisher per leg).
            nan_samples: joint -> NaN positions interpolated.
            missing_joint_samples: joint -> messages lacking the joint (interpolated).
            imu_samples_outside: joint samples left NaN outside the IMU's span.
            salvaged / lost: recorder time ranges. fast_decoded: messages decoded vectorised.
            resolved_topics: role -> topic read in place of an absent default topic (the
            log's only topic of the role's type; said in ``warnings`` too).
            joint_log_names: robot joint -> its name in the log, for the renamed joints.
            warnings: human-readable list, one line per problem.
    """

    source: str
    format: str
    topics: dict[str, str]
    joint_names: tuple[str, ...] = ()
    time_span_s: tuple[float, float] = (float("nan"), float("nan"))
    duration_s: float = 0.0
    message_counts: dict[str, int] = field(default_factory=dict)
    rates_hz: dict[str, float] = field(default_factory=dict)
    gaps: list[Gap] = field(default_factory=list)
    imu_clock_offset_s: float | None = None
    imu_clock_drift_ppm: float | None = None
    imu_clock_offset_applied: bool = False
    dropped: dict[str, int] = field(default_factory=dict)
    duplicates: dict[str, int] = field(default_factory=dict)
    out_of_order: dict[str, int] = field(default_factory=dict)
    clock_jumps: dict[str, int] = field(default_factory=dict)
    merged_partial: dict[str, int] = field(default_factory=dict)
    nan_samples: dict[str, int] = field(default_factory=dict)
    missing_joint_samples: dict[str, int] = field(default_factory=dict)
    imu_samples_outside: int = 0
    salvaged: list[TimeRange] = field(default_factory=list)
    lost: list[TimeRange] = field(default_factory=list)
    fast_decoded: int = 0
    resolved_topics: dict[str, str] = field(default_factory=dict)
    joint_log_names: dict[str, str] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (inf/NaN become None)."""
        return json_safe(asdict(self))


@dataclass
class Telemetry:
    """Time-aligned telemetry on the joint-state clock, in the robot's joint order.

    Attributes:
        t: (N,) float64 s, joint-state header stamps. stamp_ns: (N,) int64 ns, the same.
        joint_names: (J,) names, column order of q, qd, effort.
        q: (N, J) rad. qd: (N, J) rad/s. effort: (N, J) N·m (as logged; biased).
        imu_quat_xyzw: (N, 4) attitude in {W}, unit quaternion (x, y, z, w), slerp-resampled;
            NaN where t is over half an IMU period outside the IMU's span, or without IMU.
        gyro: (N, 3) rad/s, body frame, linear interpolation. accel: (N, 3) m/s², body frame.
        corner_heights: corner number (from ``corner_k``) -> RangeSeries, m.
        tire_compressions: tire number (from ``tire_k``) -> RangeSeries, m.
        metadata: :class:`IngestMetadata`.
    """

    t: NDArray[np.float64]
    stamp_ns: NDArray[np.int64]
    joint_names: tuple[str, ...]
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    effort: NDArray[np.float64]
    imu_quat_xyzw: NDArray[np.float64]
    gyro: NDArray[np.float64]
    accel: NDArray[np.float64]
    corner_heights: dict[int, RangeSeries]
    tire_compressions: dict[int, RangeSeries]
    metadata: IngestMetadata

    def __len__(self) -> int:
        return int(self.t.size)
