"""Fixtures of the simulator tests: true springs and short simulated runs of the tiny plan
(tests/simulate/_plans.py) and of the calibration routine."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.robot.model import Robot
from pipeline.simulate.config import SimulationConfig
from pipeline.simulate.run import Simulation, simulate
from pipeline.simulate.springs_truth import true_springs
from pipeline.statics.springs import Springs
from tests.simulate._plans import tiny_plan


@pytest.fixture(scope="session")
def springs() -> Springs:
    return true_springs(6, np.random.default_rng(7))


@pytest.fixture(scope="session")
def tiny_sim(athlete: Robot, springs: Springs) -> Simulation:
    """The tiny plan with long holds (3 s after every move): ~19 s, ~950 joint samples."""
    cfg = SimulationConfig(seed=11, hold_s=3.0)
    return simulate(athlete, tiny_plan(athlete), springs, cfg)


@pytest.fixture(scope="session")
def short_sim(athlete: Robot, springs: Springs) -> Simulation:
    """The tiny plan with the default timing (a small log for the writer tests)."""
    return simulate(athlete, tiny_plan(athlete), springs, SimulationConfig(seed=3))


@pytest.fixture(scope="session")
def calibration_sim(athlete: Robot, springs: Springs) -> Simulation:
    """The calibration routine with 2 s holds and 10 Hz laser rounds."""
    from pipeline.simulate.calibration_routine import calibration_plan

    cfg = SimulationConfig(seed=5, calibration_hold_s=2.0, range_rate_hz=10.0)
    return simulate(athlete, calibration_plan(athlete), springs, cfg)
