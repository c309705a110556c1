"""Leg odometry: the world footfalls of every step against the plan the simulator executed
(read here from the truth sidecar, never by the estimator), and the body's track."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.simulate import read_truth
from tests.estimate.conftest import SAMPLES, Case


@pytest.mark.parametrize("which", ["sample_reference", "sample_sway"])
def test_footfalls_match_the_plan(which: str, request: pytest.FixtureRequest) -> None:
    case: Case = request.getfixturevalue(which)
    _, meta = read_truth(SAMPLES / f"{case.name}.truth.json")
    plan = meta["plan"]["moves"]
    lifts = [m for m in plan if m["kind"] == "lift"]
    plants = [m for m in plan if m["kind"] == "plant"]
    assert [s.leg for s in case.est.steps] == [m["leg"] for m in lifts]
    for step, lift, plant in zip(case.est.steps, lifts, plants, strict=True):
        leg = step.leg - 1
        np.testing.assert_allclose(step.lift_contact_world_m,
                                   lift["start"]["contacts_world_m"][leg], atol=3e-3)
        np.testing.assert_allclose(step.plant_contact_world_m,
                                   plant["goal"]["contacts_world_m"][leg], atol=3e-3)
    # the body's track over the walk: within millimetres of the truth (sagged) pose
    err = np.abs(case.est.base_pose[:, :3] - case.truth["base_pose"][:, :3]).max(axis=0)
    assert err.max() < 3e-3
