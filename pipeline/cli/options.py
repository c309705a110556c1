"""Command-line options several commands share, validated in one place.

In: an argparse parser. Out: the option added with its parse-time check, so a bad value is a
usage error (one line, exit 2) before any work, the same in every command: ``--payload``, and
the options for logs whose names differ (``--mapping``, ``--joint-states``, ``--imu``, the
Range topics, ``--msg``, ``--joint-names``), which every command that reads a log takes, so a
hint such as "pass --joint-states TOPIC" is valid wherever it is printed, and ``--robot FILE``
(every command: the robot file, default the shipped ATHLETE; :func:`robot_from_args` loads it,
a bad file is one line naming the file and item).
For the parsed arguments of any command, :func:`check_command_paths`: its inputs are files,
never its outputs.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pipeline.errors import UsageError
from pipeline.ingest.errors import MappingError
from pipeline.ingest.mapping import TopicMapping

MAX_PAYLOAD_KG = 1.0e5
"""Largest payload accepted, kg (far beyond any walking robot; keeps the statics finite)."""


def _number(text: str, unit: str) -> float:
    """``text`` as a float; ArgumentTypeError when it is not a number (in ``unit``)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number ({unit})") from None


def payload_kg(text: str) -> float:
    """argparse type of ``--payload``: a finite mass in 0 .. MAX_PAYLOAD_KG kg."""
    value = _number(text, "kg")
    if not (math.isfinite(value) and 0.0 <= value <= MAX_PAYLOAD_KG):
        raise argparse.ArgumentTypeError(
            f"{text}: must be a finite mass in 0..{MAX_PAYLOAD_KG:g} kg")
    return value


def add_payload_argument(parser: argparse.ArgumentParser | argparse._ArgumentGroup,
                         help_text: str = "payload at the chassis centre of mass, kg "
                                          "(default 0)") -> None:
    """Add ``--payload KG`` (default 0), checked by :func:`payload_kg`."""
    parser.add_argument("--payload", type=payload_kg, default=0.0, metavar="KG", help=help_text)


ROBOT_HELP = ("robot file (TOML: [robot] urdf, [[legs]], [stand], ...; docs/formats.md), e.g. "
              "--robot my_robot.toml, or the name of a shipped robot when no such file exists: "
              "athlete, quadruped (default: the shipped ATHLETE)")


def robot_path(text: str) -> Path:
    """argparse type of ``--robot``: the file ``text``, or, when no file of that name exists,
    the shipped robot file it names (``athlete``, ``quadruped``:
    :func:`pipeline.robot.shipped.shipped_robot_file`); otherwise ``Path(text)``, which the
    robot-file loader then refuses in one line."""
    from pipeline.robot.shipped import shipped_robot_file

    path = Path(text)
    if path.exists():
        return path
    shipped = shipped_robot_file(text)
    return path if shipped is None else shipped


def add_robot_argument(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """Add ``--robot FILE`` (default: the shipped ATHLETE; a shipped robot's name resolved by
    :func:`robot_path`), loaded by :func:`robot_from_args`."""
    parser.add_argument("--robot", type=robot_path, default=None, metavar="FILE",
                        help=ROBOT_HELP)


def robot_from_args(args: argparse.Namespace, payload_kg: float = 0.0) -> Any:
    """The :class:`~pipeline.robot.model.Robot` of ``--robot`` (the shipped ATHLETE without
    it, or when it names the shipped ATHLETE's robot file or a copy of it and its URDF),
    carrying ``payload_kg`` at the chassis.

    Raises:
        RobotModelError: a robot file that cannot form a robot (one line naming the file
            and the item).
    """
    from pipeline.robot.model import default_robot, load_robot_file
    from pipeline.robot.shipped import shipped_robot_name

    path = getattr(args, "robot", None)
    robot = default_robot() if path is None else load_robot_file(path)
    if path is not None and shipped_robot_name(robot) == "athlete":
        robot = default_robot()  # the shipped ATHLETE's files (or a copy): ATHLETE itself
    return robot.with_payload(payload_kg) if payload_kg else robot


MIN_WINDOW_S = 1.0
"""Shortest estimate window, s (each window is estimated with 30 s of context either side)."""


def window_s(text: str) -> float:
    """argparse type of ``--window-s``: a finite length of at least MIN_WINDOW_S seconds."""
    value = _number(text, "s")
    if not (math.isfinite(value) and value >= MIN_WINDOW_S):
        raise argparse.ArgumentTypeError(
            f"{text}: must be a finite length of at least {MIN_WINDOW_S:g} s")
    return value


def add_window_argument(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """Add ``--window-s S`` (default 300), the estimate's window, checked by :func:`window_s`."""
    parser.add_argument("--window-s", type=window_s, default=300.0, metavar="S",
                        help="estimate the log in windows of S seconds (default 300; memory "
                             "grows with it; each window sees 30 s of context either side)")


def add_ground_argument(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """Add ``--ground {flat,slope,auto}`` (default auto), the estimate's ground model
    (:mod:`pipeline.estimate.terrain`)."""
    parser.add_argument("--ground", choices=("flat", "slope", "auto"), default="auto",
                        help="the ground the walk stood on: flat (the planted feet's plane is "
                             "level), slope (it may be inclined: the IMU gives the tilt where "
                             "it sees one; give the IMU's mounting) or auto (default: a slope "
                             "when the IMU, its mounting given, sees the whole walk tilted)")


MAPPING_EPILOG = """logs whose names differ (every log-reading command takes these options):
  --mapping site.toml                  [topics], [types] and [joint_names] tables
  --joint-states /athlete/joint_states --imu /xsens/imu
  --joint-names L1_HY=leg1_hip_yaw,L1_HP=leg1_hip_pitch,...   or all the log's names in the
                                       robot's joint order (ATHLETE: leg1_hip_yaw, ...,
                                       leg6_ankle_roll)
  --robot quad.toml                    the robot file's [log_names] apply first (the mapping
                                       file's [joint_names] and --joint-names win over them)
A default topic the log lacks is replaced by the log's only topic of the same type (said in
the output); flags beat the --mapping file.
"""


def add_mapping_arguments(parser: argparse.ArgumentParser, *, joints: bool = True) -> None:
    """The topic-mapping options: ``--mapping``, one flag per role, ``--msg`` and (with
    ``joints``, every command that reads a log's joint states) ``--joint-names``."""
    group = parser.add_argument_group(
        "logs whose names differ (defaults and the mapping file: docs/formats.md; flags beat "
        "--mapping)")
    group.add_argument("--mapping", metavar="TOML", type=Path,
                       help="mapping file with [topics], [types] and [joint_names] tables")
    group.add_argument("--joint-states", metavar="TOPIC", help="sensor_msgs/JointState topic")
    group.add_argument("--imu", metavar="TOPIC", help="sensor_msgs/Imu topic ('' = none)")
    group.add_argument("--corner-heights", metavar="TOPIC", help="sensor_msgs/Range topic")
    group.add_argument("--tire-compression", metavar="TOPIC", help="sensor_msgs/Range topic")
    group.add_argument("--msg", metavar="TYPE=FILE", action="append", default=[],
                       help="register a .msg definition, e.g. my_msgs/msg/Foo=Foo.msg "
                            "(repeatable)")
    if joints:
        group.add_argument("--joint-names", metavar="NAMES",
                           help="the log's joint names: LOG_NAME=ROBOT_JOINT pairs separated "
                                "by commas (where they differ), or all the log's names in "
                                "the robot's joint order")


def mapping_from_args(args: argparse.Namespace, robot: Any = None) -> TopicMapping:
    """Defaults, then ``--mapping``, then the flags (each .msg file must exist). The joint
    renames are, lowest first, the robot file's ``[log_names]``, the mapping file's
    ``[joint_names]`` and ``--joint-names`` (a robot joint renamed by a later one takes its
    name from it), checked against the joints of ``robot`` (default: the shipped ATHLETE's)."""
    from pipeline.ingest.mapping import layered_renames, with_robot_log_names
    from pipeline.robot.names import default_joint_names

    names = default_joint_names() if robot is None else tuple(robot.joint_names)
    mapping = TopicMapping()
    if args.mapping is not None:
        mapping = TopicMapping.from_toml(args.mapping, mapping)
    files: list[tuple[str, Path]] = []
    for item in args.msg:
        name, sep, file = item.partition("=")
        if not sep or name.count("/") != 2 or not file:
            raise UsageError(f"--msg {item!r}: expected TYPE=FILE, e.g. my_msgs/msg/Foo=Foo.msg")
        files.append((name, Path(file)))
    topics: dict[str, str | None] = {
        "joint_states": args.joint_states, "imu": args.imu,
        "corner_heights": args.corner_heights, "tire_compression": args.tire_compression}
    renames = parse_joint_names(getattr(args, "joint_names", None), names)
    if renames is not None:
        renames = layered_renames(mapping.joint_names, renames)
    mapping = mapping.with_overrides(topics=topics, msg_files=files, joint_names=renames)
    if robot is not None:
        mapping = with_robot_log_names(mapping, robot)
    if renames is not None:
        try:
            mapping.log_joint_names(names)
        except MappingError as err:
            raise UsageError(str(err)) from err
    else:
        mapping.log_joint_names(names)  # a bad [joint_names] table: before any work
    return mapping


def parse_joint_names(text: str | None, robot_joints: Sequence[str]
                      ) -> list[tuple[str, str]] | None:
    """``--joint-names`` -> (name in the log, robot joint) pairs (None when not given).

    Two forms: ``LOG=ROBOT,...`` pairs, or the log's names of every robot joint in
    ``robot_joints`` order. Empty or repeated names, a list of the wrong length: usage error.
    """
    if text is None:
        return None
    items = [n.strip() for n in text.split(",")]
    example = "e.g. L1_HY=leg1_hip_yaw,L1_HP=leg1_hip_pitch"
    if not any(items) or "" in items:
        raise UsageError(f"--joint-names {text!r}: give the log's joint names separated by "
                         f"commas, none empty, {example}")
    repeated = sorted({n for n in items if items.count(n) > 1})
    if repeated:
        raise UsageError(f"--joint-names: {', '.join(repeated)} given more than once")
    if any("=" in n for n in items):
        pairs = [tuple(p.strip() for p in n.split("=", 1)) for n in items]
        bad = [n for n, p in zip(items, pairs, strict=True) if len(p) != 2 or not all(p)]
        if bad:
            raise UsageError(f"--joint-names: {bad[0]!r} is not LOG_NAME=ROBOT_JOINT; give "
                             f"every item so, {example}")
        return [(p[0], p[1]) for p in pairs]
    if len(items) != len(robot_joints):
        raise UsageError(f"--joint-names: {len(items)} names given, the robot has "
                         f"{len(robot_joints)} joints ({robot_joints[0]}, ...); give the log's "
                         f"name of each, in that order, or LOG_NAME=ROBOT_JOINT pairs, "
                         f"{example}")
    return [(log_name, robot) for log_name, robot in zip(items, robot_joints, strict=True)
            if log_name != robot]


INPUT_OPTIONS: dict[str, str] = {
    "log": "log", "logs": "log", "calibration": "--calibration", "reference": "--reference",
    "sway": "--sway", "springs": "--springs", "rig": "--rig", "mapping": "--mapping",
    "robot": "--robot", "msg": "--msg",
}
"""Parsed arguments that name a file a command reads -> how the command line calls it."""

LOG_OPTIONS = ("log", "--calibration", "--reference", "--sway")
"""Inputs that may be a directory (a ROS 2 bag), into which nothing may be written."""

OUTPUT_OPTIONS: dict[str, str] = {"output": "-o", "report": "--report"}
"""Parsed arguments that name a file or directory a command writes."""


def _paths(value: object, attr: str) -> list[Path]:
    items = value if isinstance(value, list) else [value]
    out = []
    for item in items:
        if item is None:
            continue
        text = str(item)
        if attr == "msg":
            text = text.partition("=")[2]
        if attr == "logs" and any(c in text for c in "*?["):
            continue  # a glob: batch keeps only what looks like a log
        if text:
            out.append(Path(text))
    return out


def command_inputs(args: argparse.Namespace) -> list[tuple[str, Path]]:
    """(option, path) of every file ``args`` names for reading."""
    return [(flag, p) for attr, flag in INPUT_OPTIONS.items()
            for p in _paths(getattr(args, attr, None), attr)]


def _is_dir(p: Path) -> bool:
    try:
        return p.is_dir()
    except OSError:  # a name too long, ...: the output check says what is wrong
        return False


def check_command_paths(args: argparse.Namespace) -> None:
    """Before any work: every input is a regular file or a directory (a FIFO or a device is
    refused at once, :func:`pipeline.fileio.inputs.check_input_path`), and no output is an
    input, lies inside an input directory (a ROS 2 bag) or holds an input.

    Raises:
        InputFileError: an input that is not a file or a directory.
        OutputError: an output that would replace, or be written into, an input.
    """
    from pipeline.errors import OutputError
    from pipeline.fileio.inputs import check_input_path
    from pipeline.fileio.outputs import inside, same_file

    inputs = command_inputs(args)
    for flag, path in inputs:
        check_input_path(path, flag)
    for attr, oflag in OUTPUT_OPTIONS.items():
        value = getattr(args, attr, None)
        if value is None:
            continue
        out = Path(str(value))
        for flag, path in inputs:
            if same_file(out, path):
                why = "is an input of this command"
            elif flag in LOG_OPTIONS and _is_dir(path) and inside(out, path):
                why = "is an input of this command: it lies inside the log directory"
            elif _is_dir(out) and inside(path, out):
                why = "holds an input of this command"
            else:
                continue
            raise OutputError(f"{oflag} {out} {why} ({flag} {path}); an input is never an "
                              "output: choose another output")
