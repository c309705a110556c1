"""Ground stiffness learned while walking (thesis §7.5.2): simulated ATHLETE walks on soft
patches (60 % of the tire's vertical stiffness under some footfalls) and on uniform ground,
estimated with the true tire springs (what a calibration gives). Every patch footfall must
come out soft with its stiffness within 5 % of the truth sidecar's; uniform ground must
raise no flag; a walk too short to learn from must say so and give no numbers."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pipeline.estimate import Estimate, estimate
from pipeline.estimate.files import read_estimate, write_estimate
from pipeline.gait import plan_reference_gait
from pipeline.ingest import ingest
from pipeline.logio import write_log
from pipeline.robot.model import default_robot
from pipeline.simulate import SimulationConfig, first_steps, simulate, true_springs
from pipeline.statics.springs import Springs

Walk = tuple[Estimate, Springs, dict[str, Any]]

STEPS = 6
"""A whole reverse-wave cycle: every footfall's load changes as the other feet step."""
FACTOR = 0.6


def _walk(tmp: Path, seed: int, patches: tuple[tuple[float, float, float, float], ...] = ()
          ) -> tuple[Estimate, Springs, dict[str, Any]]:
    """Simulate, write, ingest and estimate a walk (with the true tire springs); the truth
    sidecar's JSON beside it."""
    robot = default_robot()
    plan = first_steps(plan_reference_gait(robot), STEPS)
    springs = true_springs(robot.n_legs, np.random.default_rng(seed))
    sim = simulate(robot, plan, springs, SimulationConfig(seed=seed, soft_patches=patches))
    path = write_log(sim.streams, tmp / f"walk{seed}.mcap", "mcap")
    return estimate(ingest(path), robot, springs=springs), springs, sim.meta


def _plant_xy(leg: int) -> tuple[float, float]:
    plan = first_steps(plan_reference_gait(default_robot()), STEPS)
    m = next(m for m in plan.moves if m.kind == "plant" and m.leg == leg)
    return float(m.goal.contacts_world_m[leg - 1, 0]), float(m.goal.contacts_world_m[leg - 1, 1])


@pytest.fixture(scope="module")
def soft_walk(tmp_path_factory: pytest.TempPathFactory) -> Walk:
    patches = tuple((*_plant_xy(leg), 0.1, FACTOR) for leg in (6, 5))
    return _walk(tmp_path_factory.mktemp("soft"), 1, patches)


def _matching(est: Estimate, truth_ff: dict[str, Any]) -> Any:
    """The estimated footfall of the truth's stance (same leg, its middle inside it)."""
    cands = [f for f in est.footfalls if f.leg == truth_ff["leg"]
             and truth_ff["t_down"] <= 0.5 * (f.t_down + f.t_up) <= truth_ff["t_up"]]
    assert len(cands) == 1, truth_ff
    return cands[0]


def test_every_patch_footfall_is_soft_within_5_percent(soft_walk: Walk) -> None:
    est, _, meta = soft_walk
    on_patch = [f for f in meta["footfalls"] if f["factor"] < 1.0]
    assert len(on_patch) == 2  # the planted stances of legs 6 and 5 after their steps
    for tf in on_patch:
        f = _matching(est, tf)
        assert f.ground == "soft", (f, tf)
        assert abs(f.k_zz - tf["k_zz"]) <= 0.05 * tf["k_zz"], (f, tf)
        assert f.k_zz_sigma < 0.05 * tf["k_zz"]
    normal = [f for f in meta["footfalls"] if f["factor"] == 1.0]
    for tf in normal:
        assert _matching(est, tf).ground in ("normal", "unknown")


@pytest.mark.parametrize("seed", [2, 3])
def test_uniform_ground_raises_no_flag(seed: int, tmp_path: Path) -> None:
    est, springs, _ = _walk(tmp_path, seed)
    kinds = [f.ground for f in est.footfalls]
    assert "soft" not in kinds and "hard" not in kinds
    learned = [f for f in est.footfalls if f.ground == "normal"]
    assert len(learned) >= len(est.footfalls) // 2
    for f in learned:  # each learned k agrees with its leg's tire within 4 sigma
        k_true = springs.k_zz_n_per_m[f.leg - 1]
        assert abs(f.k_zz - k_true) <= 4 * f.k_zz_sigma
        assert f.k_zz_sigma < 0.1 * k_true


def test_a_walk_too_short_says_so(tmp_path: Path) -> None:
    robot = default_robot()
    plan = first_steps(plan_reference_gait(robot), 1)
    springs = true_springs(robot.n_legs, np.random.default_rng(4))
    sim = simulate(robot, plan, springs, SimulationConfig(seed=4))
    est = estimate(ingest(write_log(sim.streams, tmp_path / "short.mcap", "mcap")), robot,
                   springs=springs)
    assert all(np.isnan(f.k_zz) and np.isnan(f.k_zz_sigma) for f in est.footfalls)
    assert {f.ground for f in est.footfalls} == {"unknown"}
    assert any(w.startswith("the walk is too short to learn the ground stiffness from")
               for w in est.warnings)


def test_stiffness_round_trips_through_the_files(soft_walk: Walk, tmp_path: Path) -> None:
    est = soft_walk[0]
    write_estimate(est, tmp_path / "est")
    back = read_estimate(tmp_path / "est")
    for a, b in zip(est.footfalls, back.footfalls, strict=True):
        assert a.ground == b.ground
        assert np.allclose([a.k_zz, a.k_zz_sigma, a.x_m, a.y_m],
                           [b.k_zz, b.k_zz_sigma, b.x_m, b.y_m], equal_nan=True)
    lines = (tmp_path / "est" / "footfalls.csv").read_text().splitlines()
    assert lines[0].endswith("x_m,y_m,k_zz,k_zz_sigma,ground")
    soft = [ln for ln in lines[1:] if ln.endswith(",soft")]
    assert len(soft) == 2
