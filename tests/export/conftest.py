"""Reading an MCAP back with the mcap library's ROS 2 decoder (only the embedded schemas)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


class Decoded(NamedTuple):
    """One decoded message: topic, log time (ns), the message object."""

    topic: str
    log_time_ns: int
    ros_msg: Any


def read_ros2(path: Path, topics: Sequence[str] | None = None) -> list[Decoded]:
    """Every message of ``topics`` (all if None) in log-time order, decoded."""
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [Decoded(channel.topic, message.log_time, msg) for _schema, channel, message, msg
                in reader.iter_decoded_messages(topics=topics, log_time_order=True)]
