"""Slips of a loaded foot (thesis §7.5.4: up to 5 cm downhill at 14°): simulated slides of
1-5 cm, one of them during a body shift, each found on its leg within 0.5 s of its start
with its distance within 20 % (or 5 mm) of the truth sidecar's; no slip on the shipped
sample walks nor on an uneven-ground walk."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pipeline.estimate import Estimate, estimate
from pipeline.gait import plan_reference_gait
from pipeline.ingest import ingest
from pipeline.logio import write_log
from pipeline.robot.model import default_robot
from pipeline.simulate import SimulationConfig, first_steps, simulate, true_springs
from pipeline.simulate.plans import footfall_key, on_uneven_ground
from tests.estimate.conftest import Case

SLIPS = ((4.0, 4, 0.0, 0.02), (7.5, 1, 0.01, 0.0), (11.0, 2, 0.03, 0.0),
         (18.0, 3, -0.03, -0.04))
"""(t s since the start, leg, dx, dy m): 20 mm while the others stand, 10 mm during the
body shift of 6.8-8.8 s, 30 mm and 50 mm while another foot swings."""


def _estimate(tmp: Path, name: str, plan: Any, cfg: SimulationConfig
              ) -> tuple[Estimate, dict[str, Any]]:
    robot = default_robot()
    springs = true_springs(robot.n_legs, np.random.default_rng(cfg.seed))
    sim = simulate(robot, plan, springs, cfg)
    path = write_log(sim.streams, tmp / f"{name}.mcap", "mcap")
    return estimate(ingest(path), robot, springs=springs), sim.meta


@pytest.fixture(scope="module")
def slipped(tmp_path_factory: pytest.TempPathFactory) -> tuple[Estimate, dict[str, Any]]:
    plan = first_steps(plan_reference_gait(default_robot()), 3)
    return _estimate(tmp_path_factory.mktemp("slip"), "slips", plan,
                     SimulationConfig(seed=2, slips=SLIPS))


def test_every_slip_found_on_its_leg_time_and_distance(slipped: tuple[Estimate, dict]) -> None:
    est, meta = slipped
    truth = meta["slips"]
    assert len(truth) == len(SLIPS)
    assert len(est.slips) == len(truth)
    for tr in truth:
        found = [s for s in est.slips if s.leg == tr["leg"]
                 and abs(s.t_start - tr["t_start"]) <= 0.5]
        assert len(found) == 1, (tr, est.slips)
        s = found[0]
        assert abs(s.distance_m - tr["distance_m"]) <= max(0.2 * tr["distance_m"], 0.005)
        assert np.hypot(s.dx_m - tr["dx_m"], s.dy_m - tr["dy_m"]) <= max(
            0.2 * tr["distance_m"], 0.005)
    assert any("slid" in w for w in est.warnings)
    assert est.to_dict()["slips"][0]["leg"] == est.slips[0].leg


def test_a_slipping_foot_stays_planted(slipped: tuple[Estimate, dict]) -> None:
    est, _ = slipped
    # legs 1-3 stand all walk long: one footfall each, none taken for a step
    for leg in (1, 2, 3):
        assert len([f for f in est.footfalls if f.leg == leg]) == 1
    assert [(m.kind, m.leg) for m in est.moves if m.kind != "shift"] == [
        (k, leg) for leg in (6, 5, 4) for k in ("lift", "swing", "plant")]


def test_no_slip_on_the_sample_walks(sample_reference: Case, sample_sway: Case) -> None:
    assert sample_reference.est.slips == ()
    assert sample_sway.est.slips == ()


def test_no_slip_on_uneven_ground(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    heights: dict[tuple[int, int, int], float] = {}

    def ground(leg: int, xy: np.ndarray) -> float:
        key = (leg, *footfall_key(xy))
        if key not in heights:
            heights[key] = float(rng.uniform(-0.03, 0.03))
        return heights[key]

    plan = on_uneven_ground(first_steps(plan_reference_gait(default_robot()), 3), ground)
    est, _ = _estimate(tmp_path, "uneven", plan, SimulationConfig(seed=5))
    assert est.slips == ()
