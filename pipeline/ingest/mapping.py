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

    [joint_names]                # name in the log = the robot's joint name, where they differ
    L1_HY = "leg1_hip_yaw"

A role left at its default topic that the log lacks may be resolved to the log's only topic of
the role's type (:mod:`pipeline.ingest.resolve`); a role set in the file or by a flag never is.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Protocol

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
        joint_names: (name in the log, robot joint name) pairs, where the log names a joint
            otherwise than the robot; ``joint_names_source`` says where they were given
            (``"site.toml: [joint_names]"``, ``"--joint-names"``), for error messages.
        explicit: the roles whose topic a file or flag set (never resolved automatically).
        robot_source: the robot the joint names are of, for error messages (``"robot file
            quad.toml"``; :func:`with_robot_log_names`).
    """

    joint_states: str = DEFAULT_TOPICS["joint_states"]
    imu: str = DEFAULT_TOPICS["imu"]
    corner_heights: str = DEFAULT_TOPICS["corner_heights"]
    tire_compression: str = DEFAULT_TOPICS["tire_compression"]
    msg_files: tuple[tuple[str, Path], ...] = field(default=())
    joint_names: tuple[tuple[str, str], ...] = field(default=())
    joint_names_source: str = "the joint-name mapping"
    explicit: frozenset[str] = field(default=frozenset())
    robot_source: str = "the robot"

    def __post_init__(self) -> None:
        clash = shared_topic(self.topics())
        if clash is not None:
            raise MappingError(f"topic mapping: {clash}")
        check_renames(self.joint_names, self.joint_names_source)

    def log_joint_names(self, robot_names: Sequence[str]) -> tuple[str, ...]:
        """The name in the log of each robot joint (``robot_names`` order, (J,)).

        Raises:
            MappingError: a renamed joint is not one of ``robot_names``, or two robot joints
                would read the same name of the log; the message names the source and key.
        """
        known = set(robot_names)
        for log_name, robot in self.joint_names:
            if robot not in known:
                shown = ", ".join(list(robot_names)[:4])
                raise MappingError(
                    f"{self.joint_names_source}: {log_name} = {robot!r} is not a joint of the "
                    f"robot (its joints are {shown}, ...); give the robot's joint name",
                    path=self.joint_names_source)
        to_log = {robot: log_name for log_name, robot in self.joint_names}
        out = tuple(to_log.get(n, n) for n in robot_names)
        seen: dict[str, str] = {}
        for robot, log_name in zip(robot_names, out, strict=True):
            if log_name in seen:
                raise MappingError(
                    f"{self.joint_names_source}: the log's {log_name} would be read as both "
                    f"{seen[log_name]} and {robot}; map {log_name} to one robot joint and give "
                    f"the other its own name in the log", path=self.joint_names_source)
            seen[log_name] = robot
        return out

    def msg_paths(self) -> list[Path]:
        """The .msg files this mapping reads (inputs that no output may replace)."""
        return [file for _name, file in self.msg_files]

    def topics(self) -> dict[str, str]:
        """Role -> topic for the enabled roles."""
        return {r: getattr(self, r) for r in ROLES if getattr(self, r)}

    def with_overrides(
        self, *, topics: dict[str, str | None] | None = None,
        msg_files: list[tuple[str, Path]] | None = None,
        joint_names: Sequence[tuple[str, str]] | None = None,
        joint_names_source: str = "--joint-names",
    ) -> TopicMapping:
        """A copy with the given roles replaced (None values ignored), .msg files added and,
        when ``joint_names`` (log name, robot name) pairs are given, the joint renames
        replaced by them."""
        changes: dict[str, object] = {}
        set_roles = set(self.explicit)
        for role, value in (topics or {}).items():
            if role not in ROLES:
                raise MappingFlagError(f"unknown mapping role {role!r}; roles are {ROLES}")
            if value is not None:
                changes[role] = _check_topic(role, value, f"--{role.replace('_', '-')}",
                                             MappingFlagError)
                set_roles.add(role)
        changes["explicit"] = frozenset(set_roles)
        if joint_names is not None:
            pairs = tuple(joint_names)
            check_renames(pairs, joint_names_source, MappingFlagError)
            changes["joint_names"] = pairs
            changes["joint_names_source"] = joint_names_source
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
        unknown = set(data) - {"topics", "types", "joint_names"}
        if unknown:
            raise MappingError(f"{p}: unknown table(s) {sorted(unknown)}; use [topics], "
                               "[types], [joint_names]", path=p)
        topics = data.get("topics", {})
        types = data.get("types", {})
        joints = data.get("joint_names", {})
        if not all(isinstance(t, dict) for t in (topics, types, joints)):
            raise MappingError(f"{p}: [topics], [types] and [joint_names] must be tables",
                               path=p)
        for log_name, robot in joints.items():
            if not isinstance(robot, str) or not robot:
                raise MappingError(f"{p}: [joint_names] {log_name} must be the robot's joint "
                                   f"name as a string, e.g. {log_name} = \"leg1_hip_yaw\"",
                                   path=p)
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
        pairs = tuple(joints.items())
        where = f"{p}: [joint_names]"
        check_renames(pairs, where)
        out = replace(mapping, **topics, msg_files=mapping.msg_files + tuple(files),
                      explicit=mapping.explicit | set(topics))
        return replace(out, joint_names=pairs, joint_names_source=where) if pairs else out


class RobotNames(Protocol):
    """What the mapping needs of a robot (:class:`pipeline.robot.model.Robot` has it)."""

    @property
    def name(self) -> str: ...
    @property
    def log_names(self) -> dict[str, str]: ...
    @property
    def robot_file(self) -> Path | None: ...
    @property
    def is_default(self) -> bool: ...


def robot_label(robot: RobotNames) -> str:
    """How messages name a robot: ``robot file quad.toml`` (the path as given), or ``the
    default robot ATHLETE``."""
    if robot.is_default or robot.robot_file is None:
        return f"the default robot {robot.name}"
    return f"robot file {robot.robot_file}"


def with_robot_log_names(mapping: TopicMapping | None, robot: RobotNames) -> TopicMapping:
    """``mapping`` (default: the default topics) with the robot file's ``[log_names]`` (name
    in the log -> robot joint) under its own joint renames: a robot joint it renames, or a
    log name it reads, keeps the mapping's pair. Idempotent; the mapping's
    :attr:`~TopicMapping.robot_source` becomes :func:`robot_label` (for error messages)."""
    base = mapping or TopicMapping()
    label = robot_label(robot)
    pairs = layered_renames([(log, j) for log, j in robot.log_names.items() if log != j],
                            base.joint_names)
    changes: dict[str, object] = {"robot_source": label}
    if len(pairs) > len(base.joint_names):
        changes["joint_names"] = tuple(pairs)
        if not base.joint_names:
            changes["joint_names_source"] = f"[log_names] of {label}"
    return replace(base, **changes)  # type: ignore[arg-type]


def layered_renames(lower: Sequence[tuple[str, str]], upper: Sequence[tuple[str, str]]
                    ) -> list[tuple[str, str]]:
    """(name in the log, robot joint) pairs of ``upper`` over those of ``lower``: a pair of
    ``lower`` is kept unless ``upper`` renames its robot joint or reads its log name."""
    joints = {j for _log, j in upper}
    logs = {log for log, _j in upper}
    return [p for p in lower if p[1] not in joints and p[0] not in logs] + list(upper)


def check_renames(pairs: Sequence[tuple[str, str]], where: str,
                  error: type[MappingError] = MappingError) -> None:
    """(log name, robot name) pairs: no empty name, no log name or robot joint given twice."""
    logs: set[str] = set()
    robots: dict[str, str] = {}
    for log_name, robot in pairs:
        if not log_name or not robot:
            raise error(f"{where}: an empty joint name ({log_name!r} = {robot!r})", path=where)
        if log_name in logs:
            raise error(f"{where}: {log_name} is given more than once", path=where)
        if robot in robots:
            raise error(f"{where}: {robots[robot]} and {log_name} are both mapped to {robot}; "
                        "map each robot joint from one name of the log", path=where)
        logs.add(log_name)
        robots[robot] = log_name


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
