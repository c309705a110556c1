"""Topic mapping: which topic plays which role, and which extra .msg definitions to register.

In: the DESIGN.md defaults, optionally a TOML file, then command-line flags (later wins).
Out: a frozen :class:`TopicMapping`.

TOML layout (every key optional; relative .msg paths are relative to the TOML file)::

    [topics]
    joint_states = "/robot/joint_states"
    imu = "/imu/data"            # "" disables the role
    corner_heights = "/calibration/corner_heights"
    tire_compression = "/calibration/tire_compression"

    [types]                      # message type -> .msg file, for logs without definitions
    "my_msgs/msg/JointTelemetry" = "msg/JointTelemetry.msg"
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

from pipeline.ingest.errors import MappingError, brief
from pipeline.logio.topics import DEFAULT_TOPICS

ROLES: tuple[str, ...] = ("joint_states", "imu", "corner_heights", "tire_compression")


@dataclass(frozen=True)
class TopicMapping:
    """Role -> topic name ("" = role not read) and extra message definitions.

    Attributes:
        joint_states, imu, corner_heights, tire_compression: topic names.
        msg_files: (type name, .msg path) pairs registered in the typestore before decoding.
    """

    joint_states: str = DEFAULT_TOPICS["joint_states"]
    imu: str = DEFAULT_TOPICS["imu"]
    corner_heights: str = DEFAULT_TOPICS["corner_heights"]
    tire_compression: str = DEFAULT_TOPICS["tire_compression"]
    msg_files: tuple[tuple[str, Path], ...] = field(default=())

    def topics(self) -> dict[str, str]:
        """Role -> topic for the enabled roles."""
        return {r: getattr(self, r) for r in ROLES if getattr(self, r)}

    def with_overrides(
        self, *, topics: dict[str, str | None] | None = None,
        msg_files: list[tuple[str, Path]] | None = None,
    ) -> TopicMapping:
        """A copy with the given roles replaced (None values ignored) and .msg files added."""
        changes: dict[str, object] = {}
        for role, value in (topics or {}).items():
            if role not in ROLES:
                raise MappingError(f"unknown mapping role {role!r}; roles are {ROLES}")
            if value is not None:
                changes[role] = _check_topic(role, value, "flag")
        if msg_files:
            changes["msg_files"] = self.msg_files + tuple(msg_files)
        return replace(self, **changes)  # type: ignore[arg-type]

    @classmethod
    def from_toml(cls, path: str | Path, base: TopicMapping | None = None) -> TopicMapping:
        """Read a mapping TOML file over ``base`` (the defaults)."""
        p = Path(path)
        try:
            data = tomllib.loads(p.read_text(encoding="utf-8"))
        except FileNotFoundError as err:
            raise MappingError(f"{p}: mapping file not found", path=p) from err
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
            raise MappingError(f"{p}: cannot read the mapping TOML ({brief(err)}); fix the file",
                               path=p) from err
        unknown = set(data) - {"topics", "types"}
        if unknown:
            raise MappingError(f"{p}: unknown table(s) {sorted(unknown)}; use [topics], [types]",
                               path=p)
        topics = data.get("topics", {})
        types = data.get("types", {})
        if not isinstance(topics, dict) or not isinstance(types, dict):
            raise MappingError(f"{p}: [topics] and [types] must be tables", path=p)
        for role, value in topics.items():
            if role not in ROLES:
                raise MappingError(f"{p}: [topics] {role!r} is not a role; roles are {ROLES}",
                                   path=p)
            if not isinstance(value, str):
                raise MappingError(f"{p}: [topics] {role} must be a string", path=p)
            _check_topic(role, value, str(p))
        files: list[tuple[str, Path]] = []
        for name, file in types.items():
            if not isinstance(file, str) or name.count("/") != 2:
                raise MappingError(
                    f"{p}: [types] entries are \"pkg/msg/Type\" = \"file.msg\"; got {name!r}",
                    path=p)
            files.append((name, (p.parent / file)))
        mapping = base or cls()
        return replace(mapping, **topics, msg_files=mapping.msg_files + tuple(files))


def _check_topic(role: str, value: str, where: str) -> str:
    if value and not value.startswith("/"):
        raise MappingError(f"{where}: topic for {role} must start with '/', got {value!r}")
    if role == "joint_states" and not value:
        raise MappingError(f"{where}: the joint_states role cannot be disabled")
    return value
