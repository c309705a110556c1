"""A scenario's defaults come from its robot (issue 20): the payload (ATHLETE's calibrated
192 kg only on the shipped ATHLETE, else the robot file's) and the sag-compensating costs'
springs (the robot file's ``[defaults] k_zz``); the thesis scenario is the shipped ATHLETE's."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.gait.predict import DEMO_PAYLOAD_KG, Scenario, predict
from pipeline.robot.model import Robot, default_robot, load_robot_file
from pipeline.robot.quadruped import quadruped_robot_file
from pipeline.statics.springs import KGF_N, Springs


@pytest.fixture(scope="module")
def quad() -> Robot:
    return load_robot_file(quadruped_robot_file())


def test_scenario_defaults_resolve_from_the_robot(quad: Robot) -> None:
    athlete = default_robot()
    assert quad.default_k_zz_n_m is not None and not quad.is_default
    q = Scenario(sag_compensation=True).for_robot(quad)
    assert q.payload == 0.0 == quad.payload_kg
    springs = q.cost_springs
    assert springs is not None and len(springs.k_zz_n_per_m) == quad.n_legs
    np.testing.assert_array_equal(springs.k_zz_n_per_m, quad.default_k_zz_n_m)
    a = Scenario(sag_compensation=True).for_robot(athlete)
    assert a.payload == DEMO_PAYLOAD_KG == 192.0
    springs = a.cost_springs
    assert springs is not None and len(springs.k_zz_n_per_m) == 6
    np.testing.assert_allclose(springs.k_zz_n_per_m, 4.0 * KGF_N * 1000.0, rtol=1e-6)
    # a robot file's own payload is its default; an explicit payload wins over both
    assert Scenario().for_robot(quad.with_payload(12.5)).payload == 12.5
    assert Scenario(payload_kg=3.0).for_robot(athlete).payload == 3.0


def test_thesis_scenario_only_with_the_default_payload() -> None:
    assert Scenario().is_thesis_scenario
    assert Scenario().for_robot(default_robot()).is_thesis_scenario
    assert Scenario(payload_kg=DEMO_PAYLOAD_KG).is_thesis_scenario
    assert not Scenario(payload_kg=0.0).is_thesis_scenario


def test_quadruped_sag_compensation_uses_its_own_springs(quad: Robot) -> None:
    """The compensating walk without springs costs exactly as with explicit springs of the
    robot file's k_zz, and differently from ATHLETE's 4 kgf/mm (the old default)."""
    assert quad.default_k_zz_n_m is not None
    base = Scenario(distance_m=0.4, sag_compensation=True, approaches=("reference", "sway"),
                    workers=1, with_tolerances=False)
    own = predict(quad, base)
    assert own.scenario.payload == 0.0 and not own.is_thesis_scenario
    given = predict(quad, dataclasses.replace(
        base, springs=Springs.uniform(quad.n_legs, quad.default_k_zz_n_m)))
    athlete_k = predict(quad, dataclasses.replace(base, springs=Springs.uniform(quad.n_legs)))
    for name in base.approaches:
        assert own.approaches[name].peak == pytest.approx(given.approaches[name].peak,
                                                          rel=1e-12)
        assert abs(own.approaches[name].peak - athlete_k.approaches[name].peak) > 1e-6
