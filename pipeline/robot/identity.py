"""Which robot an output was made for: the ``robot`` entry every output file records.

In: a :class:`~pipeline.robot.model.Robot`. Out: a JSON-safe dict (:func:`robot_identity`):
``name``, ``robot_file`` and ``urdf`` (file names only: outputs never carry a machine's paths),
``urdf_sha256`` (of the URDF's bytes, so two files of one name are told apart), ``n_legs``,
``joints_per_leg``, ``leg_names``, ``mass_kg`` (robot plus payload) and ``default`` (the shipped
ATHLETE). :func:`same_robot` compares a recorded identity with a robot.
"""

from __future__ import annotations

import hashlib
from typing import Any

from pipeline.robot.model import Robot


def _sha256(robot: Robot) -> str | None:
    if robot.urdf_path is None:
        return None
    try:
        return hashlib.sha256(robot.urdf_path.read_bytes()).hexdigest()
    except OSError:
        return None


def robot_identity(robot: Robot) -> dict[str, Any]:
    """The ``robot`` entry of an output (module docstring)."""
    return {
        "name": robot.name,
        "robot_file": None if robot.robot_file is None else robot.robot_file.name,
        "urdf": None if robot.urdf_path is None else robot.urdf_path.name,
        "urdf_sha256": _sha256(robot),
        "n_legs": robot.n_legs,
        "joints_per_leg": robot.joints_per_leg,
        "leg_names": list(robot.leg_names),
        "mass_kg": round(robot.total_mass_kg, 6),
        "default": robot.is_default,
    }


def same_robot(recorded: dict[str, Any] | None, robot: Robot) -> bool:
    """Whether an output's recorded ``robot`` entry describes ``robot`` (the URDF's hash, the
    legs and the joint count agree; an output without an entry was made for ATHLETE)."""
    if not recorded:
        return robot.is_default
    mine = robot_identity(robot)
    keys = ("n_legs", "joints_per_leg", "leg_names")
    if any(recorded.get(k) != mine[k] for k in keys):
        return False
    theirs = recorded.get("urdf_sha256")
    return theirs is None or mine["urdf_sha256"] is None or theirs == mine["urdf_sha256"]
