"""The robot files that ship with swaylab, by name.

In: a name such as ``"quadruped"``. Out: the path of the shipped robot file of that name
(``athlete`` -> ``data/athlete.toml``, the default robot; ``quadruped`` ->
``data/quadruped.toml``, the 68 kg research quadruped of :mod:`pipeline.robot.quadruped`), or
None for any other name. The command line's ``--robot NAME`` resolves through it when no file
NAME exists (a file of that name always wins).
"""

from __future__ import annotations

from pathlib import Path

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
