"""Sensor streams: what a field log holds, as plain frozen dataclasses of numpy arrays.

In: arrays from a simulator or a test (anything array-like). Out: validated, immutable
containers that :func:`pipeline.logio.write.write_log` turns into MCAP / ROS 1 / ROS 2 logs.

Every stream keeps two clocks, as a real recorder does (docs/formats.md, "Field logs"):
``header_stamp_ns`` is the sensor's clock (``header.stamp``), ``log_time_ns`` the recorder's.
Both are int64 nanoseconds, non-negative (ROS 1 time cannot be negative). Neither needs to be
monotonic: out-of-order, duplicated and jumping stamps are legitimate content for testing
ingest. Only stamps must be finite integers; data arrays may hold NaN (a faulty sensor).

Validation happens once, in ``__post_init__``; arrays are converted to contiguous int64 /
float64 copies flagged read-only, so a stream cannot change after it was checked.
Malformed input raises :class:`pipeline.logio.errors.StreamValueError` naming the field.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pipeline.logio.errors import StreamValueError

_MAX_STAMP_NS = (2**32 - 1) * 10**9
"""Latest stamp representable in every format (ROS 1 time has uint32 seconds)."""


def _stamps(name: str, value: Any) -> NDArray[np.int64]:
    """A (N,) int64 read-only copy of ``value``; integral, finite and in [0, 2**32 s)."""
    arr = np.asarray(value)
    if arr.ndim != 1:
        raise StreamValueError(f"{name}: expected a 1-D array of ns stamps, got shape {arr.shape}")
    if arr.dtype.kind == "f":
        if not np.all(np.isfinite(arr)):
            bad = int(np.flatnonzero(~np.isfinite(arr))[0])
            raise StreamValueError(f"{name}: stamp {bad} is not finite; stamps must be integers ns")
        if not np.all(arr == np.round(arr)):
            raise StreamValueError(f"{name}: stamps must be whole nanoseconds (int64)")
    elif arr.dtype.kind not in "iu" and arr.size:
        raise StreamValueError(f"{name}: stamps must be int64 ns, got dtype {arr.dtype}")
    out = np.ascontiguousarray(arr, dtype=np.int64)
    if out.size and (out.min() < 0 or out.max() > _MAX_STAMP_NS):
        raise StreamValueError(
            f"{name}: stamps must lie in [0, {_MAX_STAMP_NS}] ns (ROS 1 time is unsigned)"
        )
    out.flags.writeable = False
    return out


def _floats(name: str, value: Any, shape: tuple[int, ...]) -> NDArray[np.float64]:
    """A float64 read-only copy of ``value`` with exactly ``shape`` (NaN allowed)."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise StreamValueError(f"{name}: not a numeric array ({err})") from err
    if arr.shape != shape:
        raise StreamValueError(f"{name}: expected shape {shape}, got {arr.shape}")
    arr = np.ascontiguousarray(arr)
    arr.flags.writeable = False
    return arr


def _set(obj: object, name: str, value: object) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True, eq=False)
class JointStateStream:
    """``sensor_msgs/JointState`` samples, one row per message.

    Attributes:
        header_stamp_ns: (N,) int64 ns, sensor clock (``header.stamp``).
        log_time_ns: (N,) int64 ns, recorder clock (MCAP log time / bag timestamp).
        names: (J,) joint names, written in this order in every message.
        position: (N, J) float64, rad.
        velocity: (N, J) float64, rad/s.
        effort: (N, J) float64, N·m.
        frame_id: ``header.frame_id`` of every message.
    """

    header_stamp_ns: NDArray[np.int64]
    log_time_ns: NDArray[np.int64]
    names: tuple[str, ...]
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    effort: NDArray[np.float64]
    frame_id: str = ""

    def __post_init__(self) -> None:
        stamp = _stamps("JointStateStream.header_stamp_ns", self.header_stamp_ns)
        log = _stamps("JointStateStream.log_time_ns", self.log_time_ns)
        if log.shape != stamp.shape:
            raise StreamValueError(
                f"JointStateStream: log_time_ns has {log.size} entries, header_stamp_ns "
                f"{stamp.size}; give one of each per message"
            )
        names = tuple(self.names)
        if not all(isinstance(n, str) and n for n in names):
            raise StreamValueError("JointStateStream.names: every name must be a non-empty str")
        if len(set(names)) != len(names):
            raise StreamValueError("JointStateStream.names: duplicate joint names")
        shape = (stamp.size, len(names))
        _set(self, "header_stamp_ns", stamp)
        _set(self, "log_time_ns", log)
        _set(self, "names", names)
        for key in ("position", "velocity", "effort"):
            _set(self, key, _floats(f"JointStateStream.{key}", getattr(self, key), shape))
        if not isinstance(self.frame_id, str):
            raise StreamValueError("JointStateStream.frame_id must be a str")

    def __len__(self) -> int:
        return int(self.header_stamp_ns.size)


@dataclass(frozen=True, eq=False)
class ImuStream:
    """``sensor_msgs/Imu`` samples, one row per message (covariances are written as zeros).

    Attributes:
        header_stamp_ns: (M,) int64 ns, sensor clock.
        log_time_ns: (M,) int64 ns, recorder clock.
        orientation_xyzw: (M, 4) float64, body attitude in {W}, quaternion (x, y, z, w).
        angular_velocity: (M, 3) float64, rad/s, body frame.
        linear_acceleration: (M, 3) float64, m/s², body frame (includes gravity reaction).
        frame_id: ``header.frame_id``.
    """

    header_stamp_ns: NDArray[np.int64]
    log_time_ns: NDArray[np.int64]
    orientation_xyzw: NDArray[np.float64]
    angular_velocity: NDArray[np.float64]
    linear_acceleration: NDArray[np.float64]
    frame_id: str = "imu_link"

    def __post_init__(self) -> None:
        stamp = _stamps("ImuStream.header_stamp_ns", self.header_stamp_ns)
        log = _stamps("ImuStream.log_time_ns", self.log_time_ns)
        if log.shape != stamp.shape:
            raise StreamValueError(
                f"ImuStream: log_time_ns has {log.size} entries, header_stamp_ns {stamp.size}"
            )
        m = stamp.size
        _set(self, "header_stamp_ns", stamp)
        _set(self, "log_time_ns", log)
        _set(self, "orientation_xyzw", _floats("ImuStream.orientation_xyzw",
                                               self.orientation_xyzw, (m, 4)))
        _set(self, "angular_velocity", _floats("ImuStream.angular_velocity",
                                               self.angular_velocity, (m, 3)))
        _set(self, "linear_acceleration", _floats("ImuStream.linear_acceleration",
                                                  self.linear_acceleration, (m, 3)))
        if not isinstance(self.frame_id, str):
            raise StreamValueError("ImuStream.frame_id must be a str")

    def __len__(self) -> int:
        return int(self.header_stamp_ns.size)


@dataclass(frozen=True, eq=False)
class RangeStream:
    """``sensor_msgs/Range`` samples on one topic, one row per message.

    Attributes:
        topic: topic name, e.g. ``/calibration/corner_heights``.
        header_stamp_ns: (K,) int64 ns, sensor clock.
        log_time_ns: (K,) int64 ns, recorder clock.
        frame_id: (K,) ``header.frame_id`` per message, e.g. ``corner_3`` or ``tire_5``.
        range_m: (K,) float64, m (written as float32, as the message type holds).
        radiation_type: 0 ultrasound, 1 infrared (laser).
        field_of_view: rad. min_range, max_range: m.
    """

    topic: str
    header_stamp_ns: NDArray[np.int64]
    log_time_ns: NDArray[np.int64]
    frame_id: tuple[str, ...]
    range_m: NDArray[np.float64]
    radiation_type: int = 1
    field_of_view: float = 0.01
    min_range: float = 0.0
    max_range: float = 5.0

    def __post_init__(self) -> None:
        if not isinstance(self.topic, str) or not self.topic.startswith("/"):
            raise StreamValueError(f"RangeStream.topic must start with '/', got {self.topic!r}")
        stamp = _stamps(f"RangeStream({self.topic}).header_stamp_ns", self.header_stamp_ns)
        log = _stamps(f"RangeStream({self.topic}).log_time_ns", self.log_time_ns)
        frames = tuple(self.frame_id)
        if not (log.size == stamp.size == len(frames)):
            raise StreamValueError(
                f"RangeStream({self.topic}): header_stamp_ns ({stamp.size}), log_time_ns "
                f"({log.size}) and frame_id ({len(frames)}) must have one entry per message"
            )
        if not all(isinstance(f, str) for f in frames):
            raise StreamValueError(f"RangeStream({self.topic}).frame_id: entries must be str")
        if self.radiation_type not in (0, 1):
            raise StreamValueError(f"RangeStream({self.topic}).radiation_type must be 0 or 1")
        _set(self, "header_stamp_ns", stamp)
        _set(self, "log_time_ns", log)
        _set(self, "frame_id", frames)
        _set(self, "range_m", _floats(f"RangeStream({self.topic}).range_m", self.range_m,
                                      (stamp.size,)))

    def __len__(self) -> int:
        return int(self.header_stamp_ns.size)


@dataclass(frozen=True, eq=False)
class SensorStreams:
    """Everything one field log holds: joint states, optionally IMU, and Range topics.

    Attributes:
        joint_states: the ``/joint_states`` stream (required).
        imu: the ``/imu/data`` stream, or None for a log without IMU.
        ranges: calibration Range streams, each on its own topic (topics must be distinct).
    """

    joint_states: JointStateStream
    imu: ImuStream | None = None
    ranges: tuple[RangeStream, ...] = field(default=())

    def __post_init__(self) -> None:
        if not isinstance(self.joint_states, JointStateStream):
            raise StreamValueError("SensorStreams.joint_states must be a JointStateStream")
        if self.imu is not None and not isinstance(self.imu, ImuStream):
            raise StreamValueError("SensorStreams.imu must be an ImuStream or None")
        ranges = tuple(self.ranges)
        if not all(isinstance(r, RangeStream) for r in ranges):
            raise StreamValueError("SensorStreams.ranges must hold RangeStream objects")
        topics = [r.topic for r in ranges]
        if len(set(topics)) != len(topics):
            raise StreamValueError(f"SensorStreams.ranges: duplicate topics {topics}")
        _set(self, "ranges", ranges)
