"""The robot files that ship with swaylab, by name.

In: a name such as ``"quadruped"``, or a loaded robot. Out: the path of the shipped robot file
of that name (``athlete`` -> ``data/athlete.toml``, the default robot; ``quadruped`` ->
``data/quadruped.toml``, the 68 kg research quadruped of :mod:`pipeline.robot.quadruped`), or
None for any other name (:func:`shipped_robot_file`); the name of the shipped robot a robot
was loaded from, or None (:func:`shipped_robot_name`: its robot file and URDF hold the shipped
files' bytes). The command line's ``--robot NAME`` resolves through the first when no file
NAME exists (a file of that name always wins); ``swaylab run`` finds a shipped robot's sample
logs through the second.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pipeline.robot.model import default_robot_file
from pipeline.robot.quadruped import quadruped_robot_file

SHIPPED_ROBOTS = ("athlete", "quadruped")
"""Names of the shipped robot files, in the order the help text lists them."""


def shipped_robot_file(name: str) -> Path | None:
    """The shipped robot file called ``name`` (case-insensitive), or None when none is.

    Raises:
        RobotModelError: the shipped quadruped's data is not on the file system (a zipped
            install; :func:`pipeline.robot.quadruped.quadruped_robot_file`).
    """
    key = name.strip().lower()
    if key == "athlete":
        return default_robot_file()
    if key == "quadruped":
        return quadruped_robot_file()
    return None


def _same_bytes(a: Path, b: Path) -> bool:
    """Whether two files hold the same bytes (False when one cannot be read)."""
    try:
        return a.read_bytes() == b.read_bytes()
    except OSError:
        return False


def shipped_robot_name(robot: Any) -> str | None:
    """The name in :data:`SHIPPED_ROBOTS` of the shipped robot ``robot`` (a
    :class:`~pipeline.robot.model.Robot`) was loaded from: its robot file and its URDF hold
    the bytes of that robot's shipped files (a copy counts); None for any other robot."""
    if getattr(robot, "is_default", False):
        return "athlete"
    mine, urdf = getattr(robot, "robot_file", None), getattr(robot, "urdf_path", None)
    if mine is None or urdf is None:
        return None
    for name in SHIPPED_ROBOTS:
        path = shipped_robot_file(name)
        if path is not None and _same_bytes(Path(mine), path) \
                and _same_bytes(Path(urdf), path.with_suffix(".urdf")):
            return name
    return None
