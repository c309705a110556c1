"""Which topic plays a role when the default one is absent: the log's only topic of its type.

In: a :class:`TopicMapping` and the log's topics (topic -> normalised message type). Out: the
mapping with each role that was left at its default topic, and whose default topic the log
lacks, moved to the log's single topic of the role's message type, plus one note per move
(``"/xsens/imu (sensor_msgs/Imu): used as the IMU, the default /imu/data is absent"``), which
ingest records in the telemetry's warnings and ``inspect`` shows. Two or more candidates are a
:class:`MissingTopicError` listing them and the flag that picks one. A role set by a mapping
file or flag is never moved; nor are the Range roles (two roles share that type, so a lone
Range topic cannot say which it is).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path

from pipeline.ingest.errors import MissingTopicError
from pipeline.ingest.mapping import ROLE_TYPES, TopicMapping

AUTO_ROLES: dict[str, str] = {"joint_states": "joint states", "imu": "IMU"}
"""The roles resolved by message type, with the words the notes use for them."""


def short_type(msgtype: str) -> str:
    """``sensor_msgs/msg/Imu`` -> ``sensor_msgs/Imu`` (as users write it)."""
    return msgtype.replace("/msg/", "/")


def resolve_topics(mapping: TopicMapping, types: Mapping[str, str], path: str | Path
                   ) -> tuple[TopicMapping, list[str]]:
    """(mapping with absent default topics resolved, notes); see the module docstring.

    Args:
        mapping: the mapping asked for.
        types: every topic of the log -> its message type (``pkg/msg/Type``).
        path: the log, for the error message.

    Raises:
        MissingTopicError: a default topic is absent and several topics of its type exist.
    """
    notes: list[str] = []
    for role, label in AUTO_ROLES.items():
        topic = getattr(mapping, role)
        if not topic or topic in types or role in mapping.explicit:
            continue
        taken = set(mapping.topics().values())
        found = sorted(t for t, ty in types.items() if ty == ROLE_TYPES[role] and t not in taken)
        if not found:
            continue  # the readers say what is missing (an error for the joint states)
        flag = f"--{role.replace('_', '-')}"
        if len(found) > 1:
            none = f", or {flag} '' to read none" if role == "imu" else ""
            raise MissingTopicError(
                f"{path}: no {label} topic {topic}, and the log has {len(found)} "
                f"{short_type(ROLE_TYPES[role])} topics: {', '.join(found)}; pass {flag} "
                f"with the one to read{none} (or set [topics] {role} in a --mapping file)",
                path=path, topic=topic)
        mapping = replace(mapping, **{role: found[0]})  # type: ignore[arg-type]
        notes.append(f"{found[0]} ({short_type(ROLE_TYPES[role])}): used as the {label} "
                     f"topic, the default {topic} is absent")
    return mapping, notes
