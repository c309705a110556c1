"""A walk on uneven ground: three reference steps with every footfall, the first stance's
included, on its own ground up to +-30 mm off the plane (thesis §5.3.5's tolerable bumps and
beyond), simulated with the ground under each foot (the tire rests at its footfall's height).
The estimate must take every such foot as planted, find each footfall's height from its
touchdown and get the forces and torque ratios of the truth sidecar."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.gait import plan_reference_gait
from pipeline.robot.model import default_robot
from pipeline.simulate import SimulationConfig, first_steps, true_springs
from pipeline.simulate.plans import footfall_key, on_uneven_ground
from tests.estimate.conftest import Case, simulated_case

BUMP_M = 0.03


@pytest.fixture(scope="module")
def uneven_walk(tmp_path_factory: pytest.TempPathFactory) -> tuple[Case, dict]:
    robot = default_robot()
    rng = np.random.default_rng(7)
    heights: dict[tuple[int, int, int], float] = {}

    def ground(leg: int, xy: np.ndarray) -> float:
        key = (leg, *footfall_key(xy))
        if key not in heights:
            heights[key] = float(rng.uniform(-BUMP_M, BUMP_M))
        return heights[key]

    plan = on_uneven_ground(first_steps(plan_reference_gait(robot), 3), ground)
    springs = true_springs(robot.n_legs, np.random.default_rng(3))
    case = simulated_case(tmp_path_factory.mktemp("uneven"), "uneven_walk", robot, plan,
                          springs, SimulationConfig(seed=5))
    return case, heights


def _transitions(case: Case) -> np.ndarray:
    """(N,) samples inside a lift or plant (partial loads) of the truth's moves."""
    t = case.truth["t"]
    out = np.zeros(t.size, dtype=bool)
    for m in case.moves:
        if m["kind"] in ("lift", "plant"):
            out |= (t >= m["t_start"]) & (t <= m["t_end"])
    return out


def test_forces_and_torque_ratios_on_uneven_ground(uneven_walk: tuple[Case, dict]) -> None:
    case, _ = uneven_walk
    est, truth = case.est, case.truth
    assert est.valid.all()
    w_leg = case.robot.weight_n / case.robot.n_legs
    quiet = ~_transitions(case)
    err = np.linalg.norm(est.forces - truth["forces"], axis=-1)
    d_tau = np.abs(est.tau_ratio - truth["tau_ratio"])
    assert np.sqrt(np.mean(err[quiet] ** 2)) <= 0.005 * w_leg
    assert np.sqrt(np.mean(err ** 2)) <= 0.01 * w_leg
    assert d_tau[quiet].max() <= 0.01
    assert d_tau.max() <= 0.02
    assert (est.in_contact == truth["in_contact"]).mean() > 0.995


def test_every_move_found_and_none_invented(uneven_walk: tuple[Case, dict]) -> None:
    case, _ = uneven_walk
    found = [(m.kind, m.leg) for m in case.est.moves]
    truth = [(m["kind"], m["leg"] or 0) for m in case.moves]
    assert found == truth
    assert not any("rests" in w for w in case.est.warnings)


def test_ground_heights_of_every_footfall(uneven_walk: tuple[Case, dict]) -> None:
    """Each footfall's height within 2 mm of the truth, {W} z = 0 on the level plane through
    the first stance (the truth's heights minus their first-stance mean)."""
    case, heights = uneven_walk
    est = case.est
    firsts = [f for f in est.footfalls if f.step == 0]
    assert sorted(f.leg for f in firsts) == list(range(1, 7))
    base = np.mean(list(heights.values())[:6])  # the first waypoint's six footfalls
    assert len(est.footfalls) == 6 + 3
    for f in est.footfalls:
        i = int(np.searchsorted(case.truth["t"], f.t_down + 1.0))
        contact_z = _true_contact_z(case, i, f.leg)
        assert abs(f.ground_z_m - (contact_z - base)) < 0.002, f
        assert 0 <= f.ground_z_sigma_m < 0.002


def _true_contact_z(case: Case, i: int, leg: int) -> float:
    """The truth's commanded tire-bottom height of a planted foot at sample i (the ground)."""
    from pipeline.robot.kinematics import leg_kinematics

    robot = case.robot
    pose0 = case.truth["base_pose"][i]
    kin = leg_kinematics(robot, pose0, case.truth["q"][i], jacobians=False, gravity=False)
    # after sag the tire is compressed into its ground: add the compression back
    fz = case.truth["forces"][i, leg - 1, 2]
    k_zz = case.springs.k_zz_n_per_m[leg - 1]
    return float(kin.contact_world_m[0, leg - 1, 2] + fz / k_zz)


def test_footfalls_file_round_trip(uneven_walk: tuple[Case, dict], tmp_path: Path) -> None:
    import csv

    from pipeline.estimate import read_estimate, write_estimate

    est = uneven_walk[0].est
    write_estimate(est, tmp_path / "est")
    with (tmp_path / "est" / "footfalls.csv").open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["leg", "step", "t_down", "t_up", "ground_z_m", "ground_z_sigma_m",
                             "x_m", "y_m", "k_zz", "k_zz_sigma", "ground"]
    assert [float(r["ground_z_m"]) for r in rows] == [f.ground_z_m for f in est.footfalls]
    # (to_dict: a stiffness not learned is NaN, which equals nothing, and JSON null)
    assert [f.to_dict() for f in read_estimate(tmp_path / "est").footfalls] == [
        f.to_dict() for f in est.footfalls]
