"""Serialise sensor streams into ROS messages (CDR for ROS 2, ROS 1 wire format).

In: :class:`pipeline.logio.streams.SensorStreams` and the topic names to use. Out: a list of
:class:`OutTopic` (topic, type, message definition, per-message bytes and times) plus the order
in which to write every message so that log time never decreases across topics.

Serialisation uses rosbags' typestores (ROS 2 Humble for CDR, ROS 1 Noetic for ROS 1), one
``serialize_cdr`` / ``serialize_ros1`` call per message: about 30 µs per 36-joint JointState.
Imu covariances are written as zeros; ROS 1 header ``seq`` is the message index on its topic.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from pipeline.logio.streams import ImuStream, JointStateStream, RangeStream, SensorStreams
from pipeline.logio.topics import IMU_TYPE, JOINT_STATE_TYPE, RANGE_TYPE

Encoding = Literal["cdr", "ros1"]

_STORES: dict[Encoding, Stores] = {"cdr": Stores.ROS2_HUMBLE, "ros1": Stores.ROS1_NOETIC}
_CACHE: dict[Encoding, Typestore] = {}


def typestore_for(encoding: Encoding) -> Typestore:
    """The rosbags typestore used to write ``encoding`` (cached)."""
    if encoding not in _CACHE:
        _CACHE[encoding] = get_typestore(_STORES[encoding])
    return _CACHE[encoding]


@dataclass(frozen=True)
class OutTopic:
    """One topic ready to write.

    Attributes:
        topic: topic name. msgtype: ROS 2 style type name, e.g. ``sensor_msgs/msg/Imu``.
        msgdef: concatenated message definition text (ros2msg, or ROS 1 full text).
        digest: RIHS01 hash (CDR) or MD5 sum (ROS 1) of the type.
        log_time_ns: (K,) int64 recorder times. payloads: K serialised messages.
    """

    topic: str
    msgtype: str
    msgdef: str
    digest: str
    log_time_ns: NDArray[np.int64]
    payloads: list[bytes]


def _time(ts: Typestore, stamp_ns: int) -> Any:
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)


def _header(ts: Typestore, enc: Encoding, stamp_ns: int, frame: str, seq: int) -> Any:
    header_cls = ts.types["std_msgs/msg/Header"]
    if enc == "ros1":
        return header_cls(seq=seq, stamp=_time(ts, stamp_ns), frame_id=frame)
    return header_cls(stamp=_time(ts, stamp_ns), frame_id=frame)


def _serializer(ts: Typestore, enc: Encoding) -> Any:
    return ts.serialize_cdr if enc == "cdr" else ts.serialize_ros1


def _digest(ts: Typestore, enc: Encoding, msgtype: str) -> tuple[str, str]:
    if enc == "cdr":
        msgdef, _ = ts.generate_msgdef(msgtype, ros_version=2)
        return msgdef, ts.hash_rihs01(msgtype)
    msgdef, md5 = ts.generate_msgdef(msgtype)
    return msgdef, md5


def _joint_payloads(js: JointStateStream, ts: Typestore, enc: Encoding) -> list[bytes]:
    cls = ts.types[JOINT_STATE_TYPE]
    ser = _serializer(ts, enc)
    names = list(js.names)
    out: list[bytes] = []
    for i in range(len(js)):
        msg = cls(
            header=_header(ts, enc, int(js.header_stamp_ns[i]), js.frame_id, i),
            name=names,
            position=js.position[i],
            velocity=js.velocity[i],
            effort=js.effort[i],
        )
        out.append(bytes(ser(msg, JOINT_STATE_TYPE)))
    return out


def _imu_payloads(imu: ImuStream, ts: Typestore, enc: Encoding) -> list[bytes]:
    cls = ts.types[IMU_TYPE]
    quat = ts.types["geometry_msgs/msg/Quaternion"]
    vec = ts.types["geometry_msgs/msg/Vector3"]
    ser = _serializer(ts, enc)
    zeros = np.zeros(9, dtype=np.float64)
    out: list[bytes] = []
    for i in range(len(imu)):
        q = imu.orientation_xyzw[i]
        w = imu.angular_velocity[i]
        a = imu.linear_acceleration[i]
        msg = cls(
            header=_header(ts, enc, int(imu.header_stamp_ns[i]), imu.frame_id, i),
            orientation=quat(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])),
            orientation_covariance=zeros,
            angular_velocity=vec(x=float(w[0]), y=float(w[1]), z=float(w[2])),
            angular_velocity_covariance=zeros,
            linear_acceleration=vec(x=float(a[0]), y=float(a[1]), z=float(a[2])),
            linear_acceleration_covariance=zeros,
        )
        out.append(bytes(ser(msg, IMU_TYPE)))
    return out


def _range_payloads(rng: RangeStream, ts: Typestore, enc: Encoding) -> list[bytes]:
    cls = ts.types[RANGE_TYPE]
    ser = _serializer(ts, enc)
    out: list[bytes] = []
    for i in range(len(rng)):
        msg = cls(
            header=_header(ts, enc, int(rng.header_stamp_ns[i]), rng.frame_id[i], i),
            radiation_type=int(rng.radiation_type),
            field_of_view=float(rng.field_of_view),
            min_range=float(rng.min_range),
            max_range=float(rng.max_range),
            range=float(rng.range_m[i]),
        )
        out.append(bytes(ser(msg, RANGE_TYPE)))
    return out


def serialize_streams(
    streams: SensorStreams, topics: dict[str, str], enc: Encoding
) -> list[OutTopic]:
    """Serialise every stream; ``topics`` maps "joint_states", "imu" and each Range topic."""
    ts = typestore_for(enc)
    out: list[OutTopic] = []

    def add(topic: str, msgtype: str, log: NDArray[np.int64], payloads: list[bytes]) -> None:
        msgdef, digest = _digest(ts, enc, msgtype)
        out.append(OutTopic(topic, msgtype, msgdef, digest, log, payloads))

    js = streams.joint_states
    add(topics["joint_states"], JOINT_STATE_TYPE, js.log_time_ns, _joint_payloads(js, ts, enc))
    if streams.imu is not None:
        add(topics["imu"], IMU_TYPE, streams.imu.log_time_ns, _imu_payloads(streams.imu, ts, enc))
    for rng in streams.ranges:
        add(topics.get(rng.topic, rng.topic), RANGE_TYPE, rng.log_time_ns,
            _range_payloads(rng, ts, enc))
    return out


def write_order(out: list[OutTopic]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """(topic index, message index) pairs sorted by log time; ties keep topic then index order.

    Returns two (total,) int64 arrays.
    """
    if not out:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    topic_idx = np.concatenate(
        [np.full(t.log_time_ns.size, k, dtype=np.int64) for k, t in enumerate(out)]
    )
    msg_idx = np.concatenate([np.arange(t.log_time_ns.size, dtype=np.int64) for t in out])
    log = np.concatenate([t.log_time_ns for t in out])
    order = np.lexsort((msg_idx, topic_idx, log))
    return topic_idx[order], msg_idx[order]
