"""Shared fixtures for the ingest tests: small synthetic logs, and a raw JointState MCAP writer
for defects the stream containers cannot express (a joint missing from some messages)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType, Writer

from pipeline.logio import SensorStreams
from pipeline.logio.serialize import typestore_for
from pipeline.logio.synthetic import synthetic_streams

JointMessage = tuple[int, int, Sequence[str], Sequence[float]]
"""(header stamp ns, log time ns, names, positions); velocity and effort = positions."""


@pytest.fixture(scope="session")
def streams() -> SensorStreams:
    """2 s of 50 Hz joint states, 100 Hz IMU, 6 + 6 Range messages."""
    return synthetic_streams(duration_s=2.0, rate_hz=50.0, imu_rate_hz=100.0, seed=1)


def joint_payload(stamp_ns: int, names: Sequence[str], pos: Sequence[float]) -> bytes:
    """One CDR sensor_msgs/msg/JointState, serialised by rosbags."""
    ts = typestore_for("cdr")
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    msg = ts.types["sensor_msgs/msg/JointState"](
        header=ts.types["std_msgs/msg/Header"](
            stamp=ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id=""),
        name=list(names), position=np.asarray(pos, float), velocity=np.asarray(pos, float),
        effort=np.asarray(pos, float))
    return bytes(ts.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


def write_joint_mcap(path: Path, messages: Sequence[JointMessage]) -> Path:
    """An MCAP with only /joint_states holding ``messages`` as given (any names/order)."""
    msgdef, _ = typestore_for("cdr").generate_msgdef("sensor_msgs/msg/JointState",
                                                     ros_version=2)
    with path.open("wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD, chunk_size=8192)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("sensor_msgs/msg/JointState", "ros2msg", msgdef.encode())
        cid = w.register_channel("/joint_states", "cdr", sid)
        for i, (stamp, log, names, pos) in enumerate(messages):
            w.add_message(cid, log_time=log, data=joint_payload(stamp, names, pos),
                          publish_time=log, sequence=i)
        w.finish()
    return path


@pytest.fixture
def joint_mcap() -> Callable[[Path, Sequence[JointMessage]], Path]:
    return write_joint_mcap
