"""General message decoding: typestores from embedded definitions, .msg files or defaults.

In: a :class:`TopicInfo` (type, encoding, embedded definition) and the mapping's .msg files.
Out: a :class:`GeneralDecoder` turning one serialised message into a rosbags message object,
and helpers reading JointState / Imu / Range fields off such objects (duck-typed, so custom
types with the same field names work too).

Order of preference for a type's definition: the one embedded in the log, then the mapping's
``.msg`` files, then rosbags' built-in store (ROS 2 Humble for CDR, ROS 1 Noetic for ROS 1).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from pipeline.ingest.errors import MessageDefinitionError, brief
from pipeline.ingest.readers.base import TopicInfo

_SEP = "=" * 80 + "\n"


def _embedded_types(info: TopicInfo) -> dict[str, Any]:
    if info.msgdef_format == "idl":
        types: dict[str, Any] = {}
        parts = (info.msgdef.split(_SEP)[1:] if info.msgdef.startswith(_SEP + "IDL: ")
                 else ["IDL: x\n" + info.msgdef])
        for part in parts:
            types.update(get_types_from_idl(part.split("\n", 1)[1]))
        return types
    return dict(get_types_from_msg(info.msgdef, info.msgtype))


def build_typestore(info: TopicInfo, msg_files: tuple[tuple[str, Path], ...],
                    source: object, warnings: list[str]) -> Typestore:
    """A typestore that knows ``info.msgtype`` (see the module docstring for the order).

    Raises:
        MessageDefinitionError: no definition anywhere, or a .msg file that does not parse.
    """
    if not info.msgtype:
        raise MessageDefinitionError(
            f"{source}: topic {info.topic} declares no message type (a channel without "
            "schema); it cannot be decoded: re-record it with its schema", path=source,
            topic=info.topic)
    store: Typestore | None = None
    if info.msgdef.strip():
        try:
            candidate = get_typestore(Stores.EMPTY)
            candidate.register(_embedded_types(info))
            if info.msgtype in candidate.types:
                store = candidate
        except Exception as err:  # a placeholder or unparsable embedded definition
            warnings.append(f"{source}: topic {info.topic}: embedded definition of "
                            f"{info.msgtype} unusable ({type(err).__name__}); using defaults")
    if store is None:
        store = get_typestore(Stores.ROS1_NOETIC if info.encoding == "ros1"
                              else Stores.ROS2_HUMBLE)
    for name, file in msg_files:
        try:
            types = get_types_from_msg(file.read_text(encoding="utf-8"), name)
        except OSError as err:
            raise MessageDefinitionError(
                f"{file}: cannot read the .msg file for {name} ({err.strerror}); fix the "
                "mapping's [types] entry", path=file) from err
        except Exception as err:
            raise MessageDefinitionError(
                f"{file}: not a valid .msg definition of {name} ({brief(err)})", path=file) from err
        try:
            store.register(types)
        except Exception as err:
            warnings.append(f"{file}: {name} not registered ({brief(err)})")
    if info.msgtype not in store.types:
        raise MessageDefinitionError(
            f"{source}: topic {info.topic}: no definition of message type {info.msgtype!r} in "
            f"the log or the built-in types; name its .msg file in the mapping ([types] "
            f"\"{info.msgtype}\" = \"path/to/Type.msg\")", path=source, topic=info.topic)
    return store


class GeneralDecoder:
    """rosbags deserialisation of one topic's messages."""

    def __init__(self, store: Typestore, msgtype: str, encoding: str) -> None:
        self.msgtype = msgtype
        self.encoding = encoding
        self._fn: Callable[[bytes, str], object] = (
            store.deserialize_ros1 if encoding == "ros1" else store.deserialize_cdr)

    def __call__(self, payload: bytes) -> Any:
        """The message object (raises rosbags' SerdeError or others on bad bytes)."""
        return self._fn(payload, self.msgtype)


def stamp_ns(msg: Any) -> int:
    """``header.stamp`` in int ns (ROS 1 and ROS 2 times both have sec/nanosec in rosbags)."""
    stamp = msg.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def joint_fields(msg: Any) -> tuple[list[str], NDArray[np.float64], NDArray[np.float64],
                                    NDArray[np.float64]]:
    """(names, position, velocity, effort) of a JointState-like message, float64 arrays."""
    return (list(msg.name), np.asarray(msg.position, dtype=np.float64),
            np.asarray(msg.velocity, dtype=np.float64), np.asarray(msg.effort, dtype=np.float64))


def imu_fields(msg: Any) -> NDArray[np.float64]:
    """(10,) float64: orientation x y z w, angular velocity x y z, linear acceleration x y z."""
    o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    return np.array([o.x, o.y, o.z, o.w, w.x, w.y, w.z, a.x, a.y, a.z], dtype=np.float64)
