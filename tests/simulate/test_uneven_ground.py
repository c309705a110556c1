"""The simulator on uneven ground: every footfall at its own height (the tire rests at its
footfall's ground height), thesis ch. 2's balance still exact: sum F = m g, the moments about
the sagged CoM vanish, every planted foot loaded and compressed into its own ground."""

from __future__ import annotations

import numpy as np

from pipeline.robot.model import default_robot
from pipeline.simulate import SimulationConfig, simulate, true_springs
from pipeline.simulate.plans import on_uneven_ground
from tests.simulate._plans import tiny_plan

HEIGHTS_M = {1: 0.025, 2: -0.02, 3: 0.0, 4: 0.015, 5: -0.03, 6: 0.01}


def test_uneven_footfalls_balance_and_load_every_planted_foot() -> None:
    robot = default_robot()
    plan = on_uneven_ground(tiny_plan(robot), lambda leg, xy: HEIGHTS_M[leg] + (
        0.02 if leg == 1 and xy[0] > 1.45 else 0.0))  # leg 1's new footfall 20 mm higher
    springs = true_springs(robot.n_legs, np.random.default_rng(2))
    sim = simulate(robot, plan, springs, SimulationConfig(seed=3, joint_rate_hz=20.0))
    ph = sim.physics
    f = ph.compliant.forces_world_n
    np.testing.assert_allclose(f.sum(axis=1), np.tile([0, 0, robot.weight_n], (len(f), 1)),
                               atol=1e-6 * robot.weight_n)
    arm = ph.compliant.contact_after_m - ph.com_world_m[:, None, :]
    np.testing.assert_allclose(np.cross(arm, f).sum(axis=1), 0.0, atol=1e-5 * robot.weight_n)
    ground = np.array([HEIGHTS_M[k + 1] for k in range(6)])
    still = ph.move_index < 0
    first = still & (np.arange(len(still)) < np.argmax(~still))
    # standing still on uneven ground: every foot touches its own ground, loaded
    assert ph.compliant.in_contact[first].all()
    np.testing.assert_allclose(ph.contacts_commanded_m[first, :, 2], np.tile(ground, (
        int(first.sum()), 1)), atol=1e-9)
    assert (ph.lift_m[first] == 0).all()
    comp = ph.compliant.compression_m[first]
    np.testing.assert_allclose(comp * springs.k_zz_n_per_m, f[first, :, 2], rtol=1e-6)
    # at the end leg 1 stands on its new footfall, 20 mm above its first one, loaded
    assert ph.compliant.in_contact[-1, 0]
    assert abs(ph.contacts_commanded_m[-1, 0, 2] - (HEIGHTS_M[1] + 0.02)) < 1e-9
    assert ph.lift_m[-1, 0] == 0.0
