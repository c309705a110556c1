"""Shared fixtures: the default robot, the quadruped test robot, random configurations."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.robot.model import Robot, default_robot, load_robot

DATA = Path(__file__).parent / "robot" / "data"


@pytest.fixture(scope="session")
def athlete() -> Robot:
    return default_robot()


@pytest.fixture(scope="session")
def quadruped() -> Robot:
    return load_robot(DATA / "quadruped.urdf", DATA / "quadruped.toml")
