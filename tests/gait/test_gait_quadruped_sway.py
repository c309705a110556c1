"""Sway on quadrupeds (thesis ch. 4): on the shipped quadruped's and ANYmal C's crawl the
predicted sway peak is at most 0.9 of the reference's and sway is no worse on any step; over
the walk's footfalls with springs (what ``swaylab run`` predicts) no worse on any step; and the
sway gait keeps the stated SSM on the support triangle at its lift and drop (Qhull, not the
code's SSM)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from pipeline.gait.footfalls import predict_walk
from pipeline.gait.gaitdefaults import sway_min_ssm_m
from pipeline.gait.predict import Prediction, Scenario, predict
from pipeline.gait.steppeaks import cost_rows, step_peaks_from_moves
from pipeline.gait.walkfootfalls import walk_footfalls_from_plan
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot, load_robot_file
from pipeline.robot.quadruped import quadruped_robot_file
from pipeline.statics.springs import Springs
from tests.robot._foreign import load_public

ACCEPT = 0.9
"""Issue 19: the predicted sway peak at most 0.9 x the reference peak."""


@pytest.fixture(scope="module")
def quad() -> Robot:
    return load_robot_file(quadruped_robot_file())


@pytest.fixture(scope="module")
def pred(quad: Robot) -> Prediction:
    return predict(quad, Scenario(distance_m=None, payload_kg=0.0, workers=2,
                                  approaches=("reference", "sway"), with_tolerances=False))


def _per_step(p: Prediction, name: str) -> dict[int, float]:
    return {s: v["peak"] for s, v in
            step_peaks_from_moves(cost_rows(p.approaches[name].cost)).items()}


def _no_worse_and_peak(p: Prediction) -> float:
    ref, sway = _per_step(p, "reference"), _per_step(p, "sway")
    assert set(ref) == set(sway) == set(range(1, p.reference.n_steps + 1))
    assert all(sway[s] <= ref[s] + 1e-9 for s in ref), {s: (ref[s], sway[s]) for s in ref}
    return p.approaches["sway"].peak / p.approaches["reference"].peak


def test_sway_cuts_the_quadrupeds_peak(pred: Prediction) -> None:
    assert pred.reference.n_steps == 23  # the default 1.38 m crawl
    assert _no_worse_and_peak(pred) <= ACCEPT


def test_sway_keeps_the_margin_on_the_triangle(quad: Robot, pred: Prediction) -> None:
    margin = sway_min_ssm_m(quad)
    plan = pred.approaches["sway"].plan
    moves = [m for m in plan.moves if m.kind in ("lift", "swing")]
    wps = [w for m in moves for w in (m.start, m.goal) if (w.lift_m > 0).any()]
    base = np.array([w.base_pose for w in wps])
    q = np.array([w.q_rad for w in wps])
    com = leg_kinematics(quad, base, q, jacobians=False, gravity=False).com_world_m
    worst = np.inf
    for w, c in zip(wps, com, strict=True):
        eq = ConvexHull(w.contacts_world_m[w.lift_m <= 0, :2]).equations
        worst = min(worst, float(-(eq[:, :2] @ c[:2] + eq[:, 2]).max()))
    assert worst >= margin - 1e-5


def test_sway_no_worse_over_the_walks_footfalls_with_springs(quad: Robot, pred: Prediction
                                                             ) -> None:
    """What ``swaylab run`` predicts for a logged crawl: the rule's body schedule over its
    footfalls, the costs on the robot's own springs after sag."""
    k = float(quad.default_k_zz_n_m)
    springs = Springs.create(4, 0.7 * k, 0.7 * k, k)
    walk = walk_footfalls_from_plan(pred.reference)
    wp = predict_walk(quad, walk, approaches=("reference", "sway"), springs=springs, workers=2,
                      with_tolerances=False)
    assert all(s.schedule == "rule" for s in wp.step_schedules)
    # no worse on any step; the peak (0.490 vs 0.543: 0.90) is step 1's plant, all four feet
    # down at the lift's optimum 0.18 m forward and 14 deg of yaw from the stand (LF_HFE)
    assert _no_worse_and_peak(wp.prediction) < 0.95


def test_sway_cuts_anymal_cs_peak(tmp_path_factory: pytest.TempPathFactory) -> None:
    robot = load_public("anymal_c", tmp_path_factory.mktemp("anymal"))
    p = predict(robot, Scenario(distance_m=0.5, payload_kg=0.0, workers=2,
                                approaches=("reference", "sway"), with_tolerances=False))
    assert _no_worse_and_peak(p) <= ACCEPT


def test_cli_predict_plans_the_robot_from_its_stand(tmp_path: Path, pred: Prediction) -> None:
    """``swaylab predict --robot FILE``: the robot's defaults (no payload, its crawl) and the
    same numbers as the library."""
    from pipeline.cli.main import main

    out = tmp_path / "q"
    code = main(["predict", "-o", str(out), "--robot", str(quadruped_robot_file()),
                 "--approaches", "reference,sway", "--workers", "2", "--no-plots",
                 "--no-tolerances"])
    assert code == 0
    doc = json.loads((out / "prediction.json").read_text())
    assert doc["robot"]["n_legs"] == 4 and doc["payload_kg"] == 0.0
    assert doc["thesis_scenario"] is False and doc["thesis_peaks"] is None
    assert doc["reference_plan"]["sequence"] == [4, 2, 3, 1]
    assert doc["reference_plan"]["n_steps"] == pred.reference.n_steps
    peaks = {n: a["peak_ratio"] for n, a in doc["approaches"].items()}
    assert peaks["reference"] == pytest.approx(pred.approaches["reference"].peak, abs=1e-9)
    assert peaks["sway"] <= ACCEPT * peaks["reference"]
