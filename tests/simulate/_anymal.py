"""ANYmal C from the installed example-robot-data package (test extra), with the robot file
of tests/simulate/data; tests that use it are skipped when the package is absent."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import pytest

from pipeline.robot.model import Robot, load_robot

ROBOT_FILE = Path(__file__).parent / "data" / "anymal_c.toml"
URDF_IN_PACKAGE = ("cmeel.prefix/share/example-robot-data/robots/anymal_c_simple_description/"
                   "urdf/anymal.urdf")


def anymal_urdf() -> Path | None:
    """The installed ANYmal C URDF, or None."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    path = Path(str(dist.locate_file(URDF_IN_PACKAGE)))
    return path if path.is_file() else None


def anymal_robot() -> Robot:
    """ANYmal C (skips the test when example-robot-data is not installed)."""
    urdf = anymal_urdf()
    if urdf is None:
        pytest.skip("example-robot-data is not installed (pip install '.[test]')")
    return load_robot(urdf, ROBOT_FILE)
