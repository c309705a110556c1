"""The simulator's soft ground and slips: a foot standing in a soft patch carries
factor x k_tire x its compression (the spring-mass balance still closes), the truth sidecar
records each stance's effective k_zz, a slide moves the foot by what was asked, and bad
options are refused with one line."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from pipeline.gait import plan_reference_gait
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import default_robot
from pipeline.simulate import SimulationConfig, first_steps, simulate, true_springs
from pipeline.simulate.errors import SimulationConfigError


@pytest.fixture(scope="module")
def soft() -> tuple:
    robot = default_robot()
    plan = first_steps(plan_reference_gait(robot), 1)
    springs = true_springs(robot.n_legs, np.random.default_rng(1))
    plant = next(m for m in plan.moves if m.kind == "plant")
    x, y = plant.goal.contacts_world_m[plant.leg - 1, :2]
    cfg = SimulationConfig(seed=1, soft_patches=((float(x), float(y), 0.1, 0.6),),
                           slips=((1.0, 2, 0.02, -0.01),))
    return robot, springs, plant.leg, simulate(robot, plan, springs, cfg)


def test_a_patch_foot_carries_factor_times_its_compression(soft: tuple) -> None:
    robot, springs, leg, sim = soft
    c = sim.physics.compliant
    end = len(sim.truth.t) - 1  # the final hold: the stepped foot stands in the patch
    k = springs.k_zz_n_per_m
    fz = c.forces_world_n[end, :, 2]
    factor = np.ones(robot.n_legs)
    factor[leg - 1] = 0.6
    assert np.allclose(fz, factor * k * c.compression_m[end], rtol=1e-9)
    assert abs(fz.sum() - robot.weight_n) < 1e-6 * robot.weight_n  # eq. 2.5 closes
    on = [f for f in sim.meta["footfalls"] if f["factor"] < 1]
    assert [(f["leg"], f["k_zz"]) for f in on] == [(leg, pytest.approx(0.6 * k[leg - 1]))]


def test_a_slip_moves_the_foot_by_what_was_asked(soft: tuple) -> None:
    robot, _, _, sim = soft
    t = sim.truth.t - sim.meta["t0_s"]
    kin = leg_kinematics(robot, sim.truth.base_pose, sim.truth.q, jacobians=False,
                         gravity=False).contact_world_m[:, 1]
    before = kin[np.argmin(np.abs(t - 0.9)), :2]
    after = kin[np.argmin(np.abs(t - 1.6)), :2]
    assert np.allclose(after - before, [0.02, -0.01], atol=1e-3)  # sag moves it < 1 mm
    assert sim.meta["slips"][0]["distance_m"] == pytest.approx(np.hypot(0.02, 0.01))


def test_bad_ground_options_are_refused() -> None:
    with pytest.raises(SimulationConfigError, match="factor"):
        SimulationConfig(soft_patches=((0.0, 0.0, 0.2, 1.5),))
    with pytest.raises(SimulationConfigError, match="slip"):
        SimulationConfig(slips=((-1.0, 1, 0.0, 0.0),))
    out = subprocess.run([sys.executable, "-m", "pipeline.cli.main", "simulate", "-o",
                          "x.mcap", "--soft-patch", "1,2,3"], capture_output=True, text=True)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
    assert "--soft-patch" in out.stderr
