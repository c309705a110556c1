"""Executing the gait planner's plans: the first steps of the reference and the sway gait,
checked against the plan and the statics of the poses."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.robot.model import Robot
from pipeline.simulate.config import SimulationConfig
from pipeline.simulate.errors import SimulationConfigError
from pipeline.simulate.plans import build_plan, first_steps
from pipeline.simulate.run import simulate
from pipeline.statics.pose import pose_statics
from pipeline.statics.springs import Springs


def test_first_steps_of_the_reference_gait(athlete: Robot, springs: Springs) -> None:
    plan = build_plan(athlete, "reference", n_steps=2)
    assert plan.kind == "reference"
    assert [m.label for m in plan.moves] == ["↑6", "→6", "↓6", "↔", "↑5", "→5", "↓5", "↔"]
    with pytest.raises(SimulationConfigError):
        first_steps(plan, 3)
    sim = simulate(athlete, plan, springs, SimulationConfig(seed=1))
    ph, tr = sim.physics, sim.truth
    # the stepping foot leaves the ground during its swing and lands on its planned footfall
    for k, tm in enumerate(sim.schedule.moves):
        rows = ph.move_index == k
        leg = tm.move.leg
        if tm.move.kind == "swing":
            assert leg is not None and not tr.in_contact[rows, leg - 1].any()
        if tm.move.kind in ("plant", "shift"):
            after = int(np.searchsorted(sim.joint_clock.t_s, tm.t_end))  # first still sample
            np.testing.assert_allclose(ph.contacts_commanded_m[after],
                                       tm.move.goal.contacts_world_m, atol=1e-6)
    # the body advanced by the planned shifts
    np.testing.assert_allclose(ph.base_pose_commanded[-1, :3],
                               plan.moves[-1].goal.base_pose[:3], atol=1e-12)
    # at still samples the truth equals the lead's pose statics at the sagged pose
    still = np.flatnonzero(sim.schedule.is_still(sim.joint_clock.t_s))[::25]
    ps = pose_statics(athlete, ph.base_pose_commanded[still], ph.q_rad[still], springs=springs,
                      lift_m=ph.lift_m[still], at_sagged_pose=True)
    np.testing.assert_allclose(tr.tau[still], ps.tau_nm, atol=1e-6)
    np.testing.assert_allclose(tr.base_pose[still], ps.base_pose_used, atol=1e-12)


def test_first_steps_of_the_sway_gait(athlete: Robot, springs: Springs) -> None:
    ref = build_plan(athlete, "reference", n_steps=2)
    plan = build_plan(athlete, "sway", n_steps=2)
    assert plan.kind == "sway"
    steps_ref = [m for m in ref.moves if m.kind != "shift"]
    steps_sway = [m for m in plan.moves if m.kind != "shift"]
    for a, b in zip(steps_ref, steps_sway, strict=True):  # the same steps and footfalls
        assert (a.kind, a.leg) == (b.kind, b.leg)
        np.testing.assert_allclose(a.goal.contacts_world_m, b.goal.contacts_world_m, atol=1e-9)
    sim = simulate(athlete, plan, springs, SimulationConfig(seed=1))
    net = sim.truth.forces.sum(axis=1)[:, 2]
    np.testing.assert_allclose(net, athlete.weight_n, rtol=1e-8)
