"""The estimate as ROS 2 topics: one message per joint-state sample, standard message types.

In: an :class:`~pipeline.estimate.Estimate` (N samples, J joints, L legs; {W} world frame,
SI units) and the (N,) log time of each sample (:mod:`pipeline.export.clock`). Out:
:class:`~pipeline.logio.serialize.OutTopic` s, CDR-serialised with rosbags' ROS 2 Humble types
(definitions embedded, so any ROS 2 or MCAP reader decodes them):

==================================== ============================= ==============================
topic                                type                          content
==================================== ============================= ==============================
``/swaylab/body_pose``               geometry_msgs/PoseStamped     sagged pose of {R} in {W}, m
``/swaylab/contact_force/legI``      geometry_msgs/WrenchStamped   ground force on foot I, {W},
                                                                   N; torque 0 (feet carry none)
``/swaylab/torque_ratio/estimated``  sensor_msgs/JointState        ``effort`` = |tau/tau_max|
``/swaylab/torque_ratio/measured``   sensor_msgs/JointState        same from the sensors
``/swaylab/joint_torque/estimated``  sensor_msgs/JointState        ``effort`` = tau, N m
``/swaylab/joint_torque/measured``   sensor_msgs/JointState        effort - bias, N m
``/swaylab/max_torque_ratio``        std_msgs/Float64MultiArray    [estimated, measured] max
                                                                   over loaded-leg joints
``/swaylab/loaded_feet``             std_msgs/UInt8MultiArray      1 per loaded foot, legs 1..L
``/swaylab/moves``                   std_msgs/String               one JSON text per move, at
                                                                   its start
==================================== ============================= ==============================

Stamped messages carry the sample's header stamp (the joint-state clock) and frame ``world``;
JointState messages have empty ``position``/``velocity``. Invalid samples (``valid`` False) carry
NaN, which plotting tools show as gaps. Serialisation is one rosbags ``serialize_cdr`` call per
message (about 20-30 µs).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pipeline.estimate import Estimate
from pipeline.logio.serialize import OutTopic, typestore_for

WORLD_FRAME = "world"
BODY_POSE = "/swaylab/body_pose"
CONTACT_FORCE = "/swaylab/contact_force/leg{leg}"
TORQUE_RATIO = "/swaylab/torque_ratio/{which}"
JOINT_TORQUE = "/swaylab/joint_torque/{which}"
MAX_TORQUE_RATIO = "/swaylab/max_torque_ratio"
LOADED_FEET = "/swaylab/loaded_feet"
MOVES = "/swaylab/moves"

POSE_TYPE = "geometry_msgs/msg/PoseStamped"
WRENCH_TYPE = "geometry_msgs/msg/WrenchStamped"
JOINT_STATE_TYPE = "sensor_msgs/msg/JointState"
FLOAT_ARRAY_TYPE = "std_msgs/msg/Float64MultiArray"
UINT8_ARRAY_TYPE = "std_msgs/msg/UInt8MultiArray"
STRING_TYPE = "std_msgs/msg/String"


class _Builder:
    """Serialises messages of the Humble typestore into OutTopics."""

    def __init__(self) -> None:
        self.ts = typestore_for("cdr")
        self.t = self.ts.types
        self.topics: list[OutTopic] = []

    def header(self, stamp_ns: int) -> Any:
        sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
        return self.t["std_msgs/msg/Header"](
            stamp=self.t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
            frame_id=WORLD_FRAME)

    def add(self, topic: str, msgtype: str, log_ns: NDArray[np.int64],
            make: Callable[[int], Any]) -> None:
        ser = self.ts.serialize_cdr
        payloads = [bytes(ser(make(i), msgtype)) for i in range(log_ns.size)]
        msgdef, _ = self.ts.generate_msgdef(msgtype, ros_version=2)
        self.topics.append(OutTopic(topic, msgtype, msgdef, self.ts.hash_rihs01(msgtype),
                                    log_ns.astype(np.int64), payloads))

    def layout(self, label: str, size: int) -> Any:
        dim = self.t["std_msgs/msg/MultiArrayDimension"](label=label, size=size, stride=size)
        return self.t["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0)


def _pose_topic(b: _Builder, est: Estimate, stamps: list[int],
                log_ns: NDArray[np.int64]) -> None:
    point, quat = b.t["geometry_msgs/msg/Point"], b.t["geometry_msgs/msg/Quaternion"]
    pose_cls, msg_cls = b.t["geometry_msgs/msg/Pose"], b.t[POSE_TYPE]
    p = est.base_pose.astype(float).tolist()
    b.add(BODY_POSE, POSE_TYPE, log_ns, lambda i: msg_cls(
        header=b.header(stamps[i]),
        pose=pose_cls(position=point(x=p[i][0], y=p[i][1], z=p[i][2]),
                      orientation=quat(x=p[i][3], y=p[i][4], z=p[i][5], w=p[i][6]))))


def _force_topics(b: _Builder, est: Estimate, stamps: list[int],
                  log_ns: NDArray[np.int64]) -> None:
    vec, wrench, msg_cls = (b.t["geometry_msgs/msg/Vector3"], b.t["geometry_msgs/msg/Wrench"],
                            b.t[WRENCH_TYPE])
    zero = vec(x=0.0, y=0.0, z=0.0)
    for leg in range(est.forces.shape[1]):
        f: list[list[float]] = est.forces[:, leg, :].astype(float).tolist()

        def make(i: int, f: list[list[float]] = f) -> Any:
            return msg_cls(header=b.header(stamps[i]),
                           wrench=wrench(force=vec(x=f[i][0], y=f[i][1], z=f[i][2]),
                                         torque=zero))

        b.add(CONTACT_FORCE.format(leg=leg + 1), WRENCH_TYPE, log_ns, make)


def _joint_topics(b: _Builder, est: Estimate, stamps: list[int],
                  log_ns: NDArray[np.int64]) -> None:
    msg_cls = b.t[JOINT_STATE_TYPE]
    names = list(est.joint_names)
    empty = np.zeros(0, dtype=np.float64)
    for topic, values in ((TORQUE_RATIO.format(which="estimated"), est.tau_ratio),
                          (TORQUE_RATIO.format(which="measured"), est.tau_ratio_measured),
                          (JOINT_TORQUE.format(which="estimated"), est.tau),
                          (JOINT_TORQUE.format(which="measured"), est.tau_measured)):
        arr = np.ascontiguousarray(values, dtype=np.float64)

        def make(i: int, arr: NDArray[np.float64] = arr) -> Any:
            return msg_cls(header=b.header(stamps[i]), name=names, position=empty,
                           velocity=empty, effort=arr[i])

        b.add(topic, JOINT_STATE_TYPE, log_ns, make)


def _summary_topics(b: _Builder, est: Estimate, log_ns: NDArray[np.int64]) -> None:
    farr, uarr = b.t[FLOAT_ARRAY_TYPE], b.t[UINT8_ARRAY_TYPE]
    both = np.ascontiguousarray(np.stack([est.max_tau_ratio, est.max_tau_ratio_measured], 1),
                                dtype=np.float64)
    lay2 = b.layout("estimated,measured", 2)
    b.add(MAX_TORQUE_RATIO, FLOAT_ARRAY_TYPE, log_ns, lambda i: farr(layout=lay2, data=both[i]))
    loaded = np.ascontiguousarray(est.in_contact, dtype=np.uint8)
    lay_l = b.layout("leg", loaded.shape[1])
    b.add(LOADED_FEET, UINT8_ARRAY_TYPE, log_ns, lambda i: uarr(layout=lay_l, data=loaded[i]))


def move_texts(est: Estimate) -> list[str]:
    """One JSON text per move (``EstimatedMove.to_dict()`` keys, sorted)."""
    return [json.dumps(m.to_dict(), sort_keys=True) for m in est.moves]


def _moves_topic(b: _Builder, est: Estimate, log_ns: NDArray[np.int64]) -> None:
    string = b.t[STRING_TYPE]
    texts = move_texts(est)
    starts = np.array([m.t_start for m in est.moves], dtype=float)
    idx = np.clip(np.searchsorted(est.t, starts), 0, max(len(est) - 1, 0))
    times = log_ns[idx] if len(est) else np.zeros(0, dtype=np.int64)
    b.add(MOVES, STRING_TYPE, times.astype(np.int64), lambda i: string(data=texts[i]))


def estimate_topics(est: Estimate, stamp_ns: NDArray[np.int64], log_ns: NDArray[np.int64]
                    ) -> list[OutTopic]:
    """The topics of the module table, in that order.

    Args:
        est: the estimate (N samples). stamp_ns: (N,) int64 sample header stamps, ns.
        log_ns: (N,) int64 log time of each sample, ns.
    """
    b = _Builder()
    stamps = [int(x) for x in np.asarray(stamp_ns, dtype=np.int64)]
    _pose_topic(b, est, stamps, log_ns)
    _force_topics(b, est, stamps, log_ns)
    _joint_topics(b, est, stamps, log_ns)
    _summary_topics(b, est, log_ns)
    _moves_topic(b, est, log_ns)
    return b.topics
