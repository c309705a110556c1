"""Topic mapping: which topic plays which role, and which extra .msg definitions to register.

In: the default topics (docs/formats.md), optionally a TOML file, then command-line flags
(later wins).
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

from dataclasses import dataclass, field, replace
from pathlib import Path

from pipeline.ingest.errors import MappingError, MappingFlagError, brief
from pipeline.logio.topics import DEFAULT_TOPICS, IMU_TYPE, JOINT_STATE_TYPE, RANGE_TYPE

ROLES: tuple[str, ...] = ("joint_states", "imu", "corner_heights", "tire_compression")

ROLE_TYPES: dict[str, str] = {"joint_states": JOINT_STATE_TYPE, "imu": IMU_TYPE,
                              "corner_heights": RANGE_TYPE, "tire_compression": RANGE_TYPE}
"""The message type each role reads. Other types are accepted only from packages that are not
ROS's own (a custom message with the same field names, decoded duck-typed)."""

STANDARD_PACKAGES: tuple[str, ...] = (
    "sensor_msgs", "std_msgs", "geometry_msgs", "nav_msgs", "tf2_msgs", "diagnostic_msgs",
    "rcl_interfaces", "rosgraph_msgs", "visualization_msgs", "builtin_interfaces", "shape_msgs",
    "trajectory_msgs", "actionlib_msgs", "stereo_msgs", "statistics_msgs", "foxglove_msgs")
"""ROS's own message packages: a topic of one of their types other than the role's is refused."""


def role_type_problem(role: str, msgtype: str) -> str | None:
    """Why a topic of ``msgtype`` cannot play ``role`` (None when it can or may).

    ``msgtype`` is normalised (``pkg/msg/Type``). The role's own type is fine; so is a type from
    a package that is not ROS's own (checked field by field when decoding); any other standard
    type (an Imu topic named as the corner heights, say) is the wrong topic.
    """
    expected = ROLE_TYPES[role]
    if not msgtype or msgtype == expected or msgtype.split("/")[0] not in STANDARD_PACKAGES:
        return None
    return f"it carries {msgtype}, the {role} role reads {expected}"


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

    def __post_init__(self) -> None:
        clash = shared_topic(self.topics())
        if clash is not None:
            raise MappingError(f"topic mapping: {clash}")

    def msg_paths(self) -> list[Path]:
        """The .msg files this mapping reads (inputs that no output may replace)."""
        return [file for _name, file in self.msg_files]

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
                raise MappingFlagError(f"unknown mapping role {role!r}; roles are {ROLES}")
            if value is not None:
                changes[role] = _check_topic(role, value, f"--{role.replace('_', '-')}",
                                             MappingFlagError)
        for name, file in msg_files or ():
            _check_msg_file(name, file, f"--msg {name}={file}", MappingFlagError)
        if msg_files:
            changes["msg_files"] = self.msg_files + tuple(msg_files)
        clash = shared_topic(_enabled(self, changes))
        if clash is not None:
            raise MappingFlagError(f"topic flags: {clash}; give each role its own topic "
                                   "(or '' to disable one)")
        return replace(self, **changes)  # type: ignore[arg-type]

    @classmethod
    def from_toml(cls, path: str | Path, base: TopicMapping | None = None) -> TopicMapping:
        """Read a mapping TOML file over ``base`` (the defaults)."""
        import tomllib  # only a mapping file needs it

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
            _check_topic(role, value, str(p), MappingError)
        files: list[tuple[str, Path]] = []
        for name, file in types.items():
            if not isinstance(file, str) or name.count("/") != 2:
                raise MappingError(
                    f"{p}: [types] entries are \"pkg/msg/Type\" = \"file.msg\"; got {name!r}",
                    path=p)
            files.append((name, _check_msg_file(name, p.parent / file, f"{p}: [types]",
                                                MappingError)))
        mapping = base or cls()
        clash = shared_topic(_enabled(mapping, topics))
        if clash is not None:
            raise MappingError(f"{p}: [topics] {clash}; give each role its own topic", path=p)
        return replace(mapping, **topics, msg_files=mapping.msg_files + tuple(files))


def _enabled(mapping: TopicMapping, changes: dict[str, object]) -> dict[str, str]:
    """Role -> topic of ``mapping`` with ``changes`` applied, enabled roles only."""
    final = {r: str(changes.get(r, getattr(mapping, r))) for r in ROLES}
    return {r: t for r, t in final.items() if t}


def shared_topic(roles: dict[str, str]) -> str | None:
    """``"/x is given to both imu and corner_heights"`` if two roles share a topic, else None."""
    seen: dict[str, str] = {}
    for role, topic in roles.items():
        if topic in seen:
            return f"{topic} is given to both {seen[topic]} and {role}"
        seen[topic] = role
    return None


def _check_topic(role: str, value: str, where: str, error: type[MappingError]) -> str:
    if value and not value.startswith("/"):
        raise error(f"{where}: topic for {role} must start with '/', got {value!r}")
    if role == "joint_states" and not value:
        raise error(f"{where}: the joint_states role cannot be disabled")
    return value


def _check_msg_file(name: str, file: Path, where: str, error: type[MappingError]) -> Path:
    """``file`` if it is a readable regular file; else ``error`` naming ``where``."""
    if not file.is_file():
        what = "is not a regular file" if file.exists() else "does not exist"
        raise error(f"{where}: the .msg file {file} {what}; give the path of the message "
                    f"definition of {name}", path=file)
    return file
