"""Ground stiffness and slips on the shipped 4-leg quadruped (any robot the robot file
describes): one cycle of its crawl with a soft patch (60 % of the tire) under its first
step's footfall and a 22 mm slide of a standing foot. The patch footfall comes out soft
within 5 % of the truth, no other footfall is flagged, the slide is found on its leg."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from pipeline.estimate import Estimate, estimate
from pipeline.ingest import ingest
from pipeline.logio import write_log
from pipeline.robot.model import load_robot_file
from pipeline.robot.quadruped import quadruped_robot_file
from pipeline.simulate import SimulationConfig, build_plan, simulate, true_springs

SLIP = (13.2, 1, 0.02, 0.01)
"""Foot 1 slides while foot 2 swings (its stance runs from the start to 26 s)."""


@pytest.fixture(scope="module")
def quad_walk(tmp_path_factory: pytest.TempPathFactory) -> tuple[Estimate, dict[str, Any]]:
    robot = load_robot_file(quadruped_robot_file())
    plan = build_plan(robot, "reference", n_steps=robot.n_legs)
    assert robot.default_k_zz_n_m is not None
    springs = true_springs(robot.n_legs, np.random.default_rng(2),
                           nominal_k_n_per_m=robot.default_k_zz_n_m)
    first = next(m for m in plan.moves if m.kind == "plant")
    x, y = first.goal.contacts_world_m[first.leg - 1, :2]
    cfg = SimulationConfig(seed=2, soft_patches=((float(x), float(y), 0.03, 0.6),),
                           slips=(SLIP,))
    sim = simulate(robot, plan, springs, cfg)
    path = write_log(sim.streams, tmp_path_factory.mktemp("quad") / "quad.mcap", "mcap")
    est = estimate(ingest(path, joint_names=robot.joint_names), robot, springs=springs)
    return est, sim.meta


def test_the_patch_footfall_is_soft_and_no_other(quad_walk: tuple[Estimate, dict]) -> None:
    est, meta = quad_walk
    for tf in meta["footfalls"]:
        f = next(f for f in est.footfalls if f.leg == tf["leg"]
                 and tf["t_down"] <= 0.5 * (f.t_down + f.t_up) <= tf["t_up"])
        if tf["factor"] < 1:
            assert f.ground == "soft"
            assert abs(f.k_zz - tf["k_zz"]) <= 0.05 * tf["k_zz"]
        else:
            assert f.ground in ("normal", "unknown")
    assert sum(tf["factor"] < 1 for tf in meta["footfalls"]) == 1


def test_the_slide_is_found(quad_walk: tuple[Estimate, dict]) -> None:
    est, meta = quad_walk
    (truth,) = meta["slips"]
    (s,) = est.slips
    assert s.leg == truth["leg"] and abs(s.t_start - truth["t_start"]) <= 0.5
    assert abs(s.distance_m - truth["distance_m"]) <= max(0.2 * truth["distance_m"], 0.005)
