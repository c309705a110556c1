"""ANYmal C from the installed example-robot-data package (test extra ``robots``) with the
team's robot file of tests/robot/robots (its URDF path filled in at load time); tests that
use it are skipped when the package is absent. The robot file names no foot stiffness:
FOOT_K_ZZ_N_M stands in for it."""

from __future__ import annotations

from pipeline.robot.model import Robot, load_robot
from tests.robot.test_public_urdfs import ROBOTS, public_urdf

FOOT_K_ZZ_N_M = 30000.0
"""ANYmal C's foot stiffness for the simulated runs, N/m: a rubber foot on hard ground,
about 4 mm under a quarter of its 52 kg."""


def anymal_robot() -> Robot:
    """ANYmal C (skips the test when example-robot-data is not installed)."""
    return load_robot(public_urdf("anymal_c"), ROBOTS / "anymal_c.toml")
