"""Walks that are not whole: logs cut mid-move (copies holding only the messages before or
after a time), a stance with no step, and two walks in one log with the robot carried and
turned between them. Each continuous walk is found, estimated on its own and described in
plain words; nothing crashes, nothing is a silent zero, and no move is reported that did not
happen."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pipeline.estimate import estimate
from pipeline.estimate.segments import describe
from pipeline.gait import plan_reference_gait
from pipeline.ingest import ingest
from pipeline.logio import write_log
from pipeline.logio.streams import SensorStreams
from pipeline.robot.model import default_robot
from pipeline.simulate import SimulationConfig, first_steps, simulate, true_springs
from tests._support import cut_streams, two_walks_streams

SPRINGS = true_springs(6, np.random.default_rng(9))


def _sim(n_steps: int, seed: int) -> Any:
    robot = default_robot()
    return simulate(robot, first_steps(plan_reference_gait(robot), n_steps), SPRINGS,
                    SimulationConfig(seed=seed))


def _estimate(streams: SensorStreams, path: Path) -> Any:
    return estimate(ingest(write_log(streams, path, "mcap")), default_robot(), springs=SPRINGS)


def _truth_moves(sim: Any, lo_s: float, hi_s: float) -> list[tuple[str, int, float, float]]:
    return [(m["kind"], m["leg"] or 0, m["t_start"], m["t_end"]) for m in sim.meta["moves"]
            if m["t_end"] > lo_s and m["t_start"] < hi_s]


def _only_real_moves(est: Any, truth: list[tuple[str, int, float, float]]) -> None:
    """Every move found overlaps a move of the truth of the same kind and leg."""
    for m in est.moves:
        assert any(k == m.kind and leg == m.leg and m.t_start < b + 0.3 and m.t_end > a - 0.3
                   for k, leg, a, b in truth), m


@pytest.fixture(scope="module")
def walk3() -> Any:
    return _sim(3, seed=11)


def test_log_cut_mid_swing_and_begun_mid_move(walk3: Any, tmp_path: Path) -> None:
    sim = walk3
    t0 = sim.meta["t0_s"]
    moves = sim.meta["moves"]
    swing2 = next(m for m in moves if m["kind"] == "swing" and m["step"] == 2)
    lift2 = next(m for m in moves if m["kind"] == "lift" and m["step"] == 2)
    # the end: cut in the middle of step 2's swing
    end = 0.5 * (swing2["t_start"] + swing2["t_end"])
    est = _estimate(cut_streams(sim.streams, 0, int(end * 1e9)), tmp_path / "end.mcap")
    assert len(est.segments) == 1 and est.valid.mean() > 0.95
    assert [(m.kind, m.leg) for m in est.moves][:4] == [
        (k, leg) for k, leg, *_ in _truth_moves(sim, t0, end)][:4]
    _only_real_moves(est, _truth_moves(sim, t0, end))
    assert len(est.steps) == 2  # step 1 whole, step 2 lifted and in the air at the end
    leg = swing2["leg"]
    assert f"the log ends with foot {leg} in the air (mid-move): its plant is not in the log" \
        in est.warnings
    assert not np.isfinite(est.steps[1].plant_contact_world_m).any()
    # the start: begin in the middle of step 2's lift (foot going up)
    start = 0.5 * (lift2["t_start"] + lift2["t_end"])
    late = _estimate(cut_streams(sim.streams, int(start * 1e9), 2 ** 62), tmp_path / "start.mcap")
    truth = sim.truth.arrays()
    rows = truth["t"] >= late.t[0] - 1e-9
    w6 = default_robot().weight_n / 6
    err = np.linalg.norm(late.forces - truth["forces"][rows], axis=-1)
    assert late.valid.mean() > 0.95
    assert np.sqrt(np.nanmean(err[late.valid] ** 2)) < 0.01 * w6
    _only_real_moves(late, _truth_moves(sim, start, 1e12))
    assert f"the log begins with foot {lift2['leg']} in the air (mid-move): its lift is not " \
        "in the log" in late.warnings
    assert [f.step for f in late.footfalls if f.leg == lift2["leg"]] != []


def test_a_stance_only_log_says_so(walk3: Any, tmp_path: Path) -> None:
    sim = walk3
    first = sim.meta["moves"][0]["t_start"]
    est = _estimate(cut_streams(sim.streams, 0, int((first - 0.3) * 1e9)), tmp_path / "stand.mcap")
    assert est.moves == () and est.steps == ()
    assert len(est.segments) == 1 and est.segments[0].n_steps == 0
    assert est.valid.all()
    assert describe(est.segments) == "no step: the log holds a stance only"
    assert "no step: the log holds a stance only" in est.warnings


@pytest.fixture(scope="module")
def two_walks(walk3: Any, tmp_path_factory: pytest.TempPathFactory
              ) -> tuple[Any, Any, Any, Path]:
    """Walk A (3 steps), a 5 s pause, then walk B (2 steps) with the robot set down again
    in the driving pose, turned 90 deg (its IMU heading jumps): one log."""
    a = walk3
    b = _sim(2, seed=12)
    streams = two_walks_streams(a.streams, b.streams, pause_s=5.0, turn_deg=90.0)
    path = tmp_path_factory.mktemp("two") / "two.mcap"
    est = _estimate(streams, path)
    return a, b, est, path


def test_two_walks_with_a_teleport_are_found_and_estimated_apart(
        two_walks: tuple[Any, Any, Any, Path]) -> None:
    a, b, est, _ = two_walks
    assert [g.n_steps for g in est.segments] == [3, 2]
    g = est.segments[1]
    assert "moved" in g.reason and g.heading_jump_deg == pytest.approx(90.0, abs=1.0)
    said = [w for w in est.warnings if w.startswith("the log holds 2 walks, 3 and 2 steps")]
    assert said and "moved while at rest" in said[0]
    # every move of both walks, and the forces of both against their truths
    truth_moves = [(m["kind"], m["leg"] or 0) for sim in (a, b) for m in sim.meta["moves"]]
    assert [(m.kind, m.leg) for m in est.moves] == truth_moves
    forces = np.concatenate([a.truth.forces, b.truth.forces])
    assert len(est) == len(forces) and est.valid.all()
    w6 = default_robot().weight_n / 6
    err = np.linalg.norm(est.forces - forces, axis=-1)
    assert np.sqrt(np.mean(err ** 2)) < 0.005 * w6
    assert [s.step for s in est.steps] == [1, 2, 3, 4, 5]
    assert est.to_dict()["segments"][1]["first_step"] == 4


def test_one_walk_is_one_segment(walk3: Any, tmp_path: Path) -> None:
    est = _estimate(walk3.streams, tmp_path / "whole.mcap")
    assert len(est.segments) == 1 and est.segments[0].reason == "start of the log"
    assert est.segments[0].n_steps == 3
    tel = ingest(tmp_path / "whole.mcap")
    gap = replace(tel, t=np.r_[tel.t[:300], tel.t[300:] + 1.0])  # a 1 s gap is not a new walk
    assert len(estimate(gap, default_robot(), springs=SPRINGS).segments) == 1


def test_the_sample_logs_are_one_walk_each(sample_reference: Any, sample_calibration: Any
                                           ) -> None:
    """Fast joint motion (the calibration routine's body shifts) is not a teleport."""
    for case in (sample_reference, sample_calibration):
        assert len(case.est.segments) == 1
        assert case.est.segments[0].n_steps == len(case.est.steps)


def test_the_windowed_estimate_finds_the_same_walks(two_walks: tuple[Any, Any, Any, Path],
                                                    tmp_path: Path) -> None:
    from pipeline.estimate.windowed import estimate_log

    _, _, est, path = two_walks
    (tmp_path / "win").mkdir()
    win = estimate_log(path, default_robot(), out_dir=tmp_path / "win", springs=SPRINGS,
                       window_s=15.0)
    assert [(g.first_step, g.n_steps, g.reason) for g in win.segments] == [
        (g.first_step, g.n_steps, g.reason) for g in est.segments]
    assert [(f.leg, f.step) for f in win.footfalls] == [(f.leg, f.step) for f in est.footfalls]
    assert np.abs(np.asarray(win.forces) - est.forces).max() < 0.01
