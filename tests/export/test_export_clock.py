"""Log times of estimate samples: header stamps read from raw CDR (both byte orders, checked
against rosbags' deserialiser) and matched to their message's log time."""

from __future__ import annotations

import numpy as np

from pipeline.export.clock import cdr_header_stamps, sample_log_times
from pipeline.logio.serialize import typestore_for


def _joint_state(stamp_ns: int, little: bool) -> bytes:
    ts = typestore_for("cdr")
    t = ts.types
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    msg = t["sensor_msgs/msg/JointState"](
        header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](
            sec=sec, nanosec=nsec), frame_id="base"),
        name=["a"], position=np.array([1.0]), velocity=np.zeros(0), effort=np.zeros(0))
    return bytes(ts.serialize_cdr(msg, "sensor_msgs/msg/JointState", little_endian=little))


def test_header_stamps_of_both_byte_orders_match_rosbags() -> None:
    ts = typestore_for("cdr")
    stamps = [1_700_000_000_123_456_789, 5, 2_000_000_000_999_999_999]
    payloads = [_joint_state(s, k % 2 == 0) for k, s in enumerate(stamps)] + [b"\x00\x01"]
    got = cdr_header_stamps(payloads)
    for k, p in enumerate(payloads[:3]):
        h = ts.deserialize_cdr(p, "sensor_msgs/msg/JointState").header.stamp
        assert got[k] == h.sec * 1_000_000_000 + h.nanosec == stamps[k]
    assert got[3] == -1  # too short to hold a stamp


def test_samples_take_their_message_log_time() -> None:
    msg_stamp = np.array([100, 200, 200, 300, 400], dtype=np.int64)  # 200 logged twice
    msg_log = np.array([103, 209, 205, 304, 406], dtype=np.int64)
    samples = np.array([100, 200, 300, 350, 400], dtype=np.int64)  # 350: repaired, no message
    got = sample_log_times(samples, msg_stamp, msg_log)
    assert got.tolist() == [103, 205, 304, 350 + 4, 406]  # first logged; median latency 4 ns
    assert sample_log_times(samples, np.full(5, -1), msg_log).tolist() == samples.tolist()
