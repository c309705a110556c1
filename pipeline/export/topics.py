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
NaN, which plotting tools show as gaps. rosbags serialises one template message per topic; the
samples are encoded from it with numpy (:mod:`pipeline.export.cdr`), byte-identical to
rosbags' own per-message serialisation.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pipeline.estimate import Estimate
from pipeline.export.cdr import fixed_layout_payloads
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
    """Builds OutTopics: rosbags serialises one template message per topic; the samples are
    encoded from it in one batch (:func:`pipeline.export.cdr.fixed_layout_payloads`)."""

    def __init__(self, log_ns: NDArray[np.int64]) -> None:
        self.ts = typestore_for("cdr")
        self.t = self.ts.types
        self.log_ns = np.asarray(log_ns, dtype=np.int64)
        self.topics: list[OutTopic] = []

    def header(self, stamp_ns: int) -> Any:
        sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
        return self.t["std_msgs/msg/Header"](
            stamp=self.t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
            frame_id=WORLD_FRAME)

    def layout(self, label: str, size: int) -> Any:
        dim = self.t["std_msgs/msg/MultiArrayDimension"](label=label, size=size, stride=size)
        return self.t["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0)

    def topic(self, topic: str, msgtype: str, payloads: list[bytes],
              log_ns: NDArray[np.int64] | None = None) -> None:
        msgdef, _ = self.ts.generate_msgdef(msgtype, ros_version=2)
        self.topics.append(OutTopic(topic, msgtype, msgdef, self.ts.hash_rihs01(msgtype),
                                    self.log_ns if log_ns is None else log_ns, payloads))

    def batch(self, topic: str, msgtype: str, values: NDArray[np.generic],
              template: Callable[[NDArray[np.generic]], Any],
              stamp_ns: NDArray[np.int64] | None) -> None:
        """One message per row of ``values`` (N, K), the last field of ``msgtype``;
        ``template(row)`` builds the rosbags message of one row."""
        first = np.ascontiguousarray(values[0] if values.shape[0] else
                                     np.zeros(values.shape[1:], values.dtype))
        tpl = bytes(self.ts.serialize_cdr(template(first), msgtype))
        self.topic(topic, msgtype, fixed_layout_payloads(tpl, values, stamp_ns))


def _pose_topic(b: _Builder, est: Estimate, stamps: NDArray[np.int64]) -> None:
    point, quat = b.t["geometry_msgs/msg/Point"], b.t["geometry_msgs/msg/Quaternion"]
    pose_cls, msg_cls = b.t["geometry_msgs/msg/Pose"], b.t[POSE_TYPE]

    def make(p: NDArray[np.generic]) -> Any:
        v = [float(x) for x in p]
        return msg_cls(header=b.header(0), pose=pose_cls(
            position=point(x=v[0], y=v[1], z=v[2]),
            orientation=quat(x=v[3], y=v[4], z=v[5], w=v[6])))

    b.batch(BODY_POSE, POSE_TYPE, np.asarray(est.base_pose, np.float64), make, stamps)


def _force_topics(b: _Builder, est: Estimate, stamps: NDArray[np.int64]) -> None:
    vec, wrench, msg_cls = (b.t["geometry_msgs/msg/Vector3"], b.t["geometry_msgs/msg/Wrench"],
                            b.t[WRENCH_TYPE])

    def make(w: NDArray[np.generic]) -> Any:
        v = [float(x) for x in w]
        return msg_cls(header=b.header(0), wrench=wrench(force=vec(x=v[0], y=v[1], z=v[2]),
                                                         torque=vec(x=v[3], y=v[4], z=v[5])))

    zeros = np.zeros((len(est), 3))
    for leg in range(est.forces.shape[1]):
        values = np.concatenate([est.forces[:, leg, :], zeros], axis=1)  # torque: feet carry none
        b.batch(CONTACT_FORCE.format(leg=leg + 1), WRENCH_TYPE, values, make, stamps)


def _joint_topics(b: _Builder, est: Estimate, stamps: NDArray[np.int64]) -> None:
    msg_cls = b.t[JOINT_STATE_TYPE]
    names = list(est.joint_names)
    empty = np.zeros(0, dtype=np.float64)

    def make(row: NDArray[np.generic]) -> Any:
        return msg_cls(header=b.header(0), name=names, position=empty, velocity=empty,
                       effort=np.asarray(row, np.float64))

    for topic, values in ((TORQUE_RATIO.format(which="estimated"), est.tau_ratio),
                          (TORQUE_RATIO.format(which="measured"), est.tau_ratio_measured),
                          (JOINT_TORQUE.format(which="estimated"), est.tau),
                          (JOINT_TORQUE.format(which="measured"), est.tau_measured)):
        b.batch(topic, JOINT_STATE_TYPE, np.asarray(values, np.float64), make, stamps)


def _summary_topics(b: _Builder, est: Estimate) -> None:
    farr, uarr = b.t[FLOAT_ARRAY_TYPE], b.t[UINT8_ARRAY_TYPE]
    both = np.stack([est.max_tau_ratio, est.max_tau_ratio_measured], 1).astype(np.float64)
    lay2 = b.layout("estimated,measured", 2)
    b.batch(MAX_TORQUE_RATIO, FLOAT_ARRAY_TYPE, both,
            lambda row: farr(layout=lay2, data=np.asarray(row, np.float64)), None)
    loaded = np.asarray(est.in_contact, dtype=np.uint8)
    lay_l = b.layout("leg", loaded.shape[1])
    b.batch(LOADED_FEET, UINT8_ARRAY_TYPE, loaded,
            lambda row: uarr(layout=lay_l, data=np.asarray(row, np.uint8)), None)


def move_texts(est: Estimate) -> list[str]:
    """One JSON text per move (``EstimatedMove.to_dict()`` keys, sorted)."""
    return [json.dumps(m.to_dict(), sort_keys=True) for m in est.moves]


def _moves_topic(b: _Builder, est: Estimate) -> None:
    string = b.t[STRING_TYPE]
    starts = np.array([m.t_start for m in est.moves], dtype=float)
    idx = np.clip(np.searchsorted(est.t, starts), 0, max(len(est) - 1, 0))
    times = b.log_ns[idx] if len(est) else np.zeros(0, dtype=np.int64)
    payloads = [bytes(b.ts.serialize_cdr(string(data=text), STRING_TYPE))
                for text in move_texts(est)]  # a few per log: variable-length strings
    b.topic(MOVES, STRING_TYPE, payloads, times.astype(np.int64))


def estimate_topics(est: Estimate, stamp_ns: NDArray[np.int64], log_ns: NDArray[np.int64],
                    *, moves: bool = True) -> list[OutTopic]:
    """The topics of the module table, in that order (``moves=False``: all but the last, for
    a block of samples; :func:`moves_topic` then gives it once for the whole log).

    Args:
        est: the estimate (N samples). stamp_ns: (N,) int64 sample header stamps, ns.
        log_ns: (N,) int64 log time of each sample, ns.
    """
    b = _Builder(log_ns)
    stamps = np.asarray(stamp_ns, dtype=np.int64)
    _pose_topic(b, est, stamps)
    _force_topics(b, est, stamps)
    _joint_topics(b, est, stamps)
    _summary_topics(b, est)
    if moves:
        _moves_topic(b, est)
    return b.topics


def moves_topic(est: Estimate, log_ns: NDArray[np.int64]) -> OutTopic:
    """The ``/swaylab/moves`` topic of the whole log (reads only ``est.t`` and the moves)."""
    b = _Builder(log_ns)
    _moves_topic(b, est)
    return b.topics[0]
