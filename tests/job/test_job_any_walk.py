"""Prediction over walks swaylab did not plan (issue: any logged walk, never lost whole).

Hand-made plans (tests/_walks.py: IK only, no gait planner) with other body schedules -- the
body shifted before the lift or during the swing, diagonal shifts, other step lengths and
headings, a turn in place, 1 to 3 steps, other leg orders, the issue's hip and knee pitch
45 deg -- are simulated on true springs, estimated, and predicted over their own footfalls
(the stages never see the plan or the truth; the test compares with them). Every step is
predicted, the sway gait costs no more than the reference on any step, and the cost the
planner gives at the pose the log shows is the simulator's true torque ratio there.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.cli.main import main
from pipeline.estimate import estimate
from pipeline.fileio.springs_file import springs_file_text
from pipeline.gait.footfalls import WalkPrediction, predict_walk
from pipeline.gait.steppeaks import step_peaks_from_moves
from pipeline.ingest import ingest
from pipeline.job.footfalls import footfalls_from_estimate
from pipeline.robot.model import Robot
from pipeline.simulate import true_springs
from pipeline.statics.springs import Springs
from tests._walks import WalkSpec, simulated_walk

POINT = 0.005
"""Half a point of tau_max: the agreement asked of the cost at a logged pose (the issue asks
about a point; measured: at most 0.16 points on these walks)."""

VARIANTS = {
    "issue_pitch45_shift_before": WalkSpec(stance="pitch45"),
    "shift_during_swing_45deg": WalkSpec(legs=(3, 4, 2), heading_rad=np.radians(45.0),
                                         schedule="during"),
    "diagonal_shifts": WalkSpec(shift_angle_rad=np.radians(40.0), shift_fraction=0.3),
    "long_steps_two": WalkSpec(legs=(5, 4), step_m=0.5, shift_fraction=0.4),
    "face2_leg_order": WalkSpec(legs=(4, 3, 5), heading_rad=np.radians(60.0)),
    "pitch45_shift_during_swing": WalkSpec(stance="pitch45", schedule="during"),
    "pitch45_turn_in_place": WalkSpec(legs=(2, 4, 6), step_m=0.0, yaw_step_rad=np.radians(4.6),
                                      stance="pitch45"),
    "one_step": WalkSpec(legs=(2,), step_m=0.4, shift_fraction=0.5),
    "pitch45_leg_order": WalkSpec(legs=(3, 1, 5), step_m=0.25, stance="pitch45"),
}
NEEDS_LOG = {"issue_pitch45_shift_before", "pitch45_leg_order", "pitch45_shift_during_swing",
             "pitch45_turn_in_place"}
"""Walks the thesis' body rule cannot walk whole (a leg out of reach): the log's poses must
be used on some step."""


@dataclass(frozen=True)
class Walked:
    """One variant: its truth (arrays, sidecar metadata), springs, footfalls and prediction."""

    spec: WalkSpec
    log: Path
    truth: Any
    meta: dict[str, Any]
    springs: Springs
    feet: Any
    legs_found: list[int]
    pred: WalkPrediction


@pytest.fixture(scope="module")
def springs() -> Springs:
    return true_springs(6, np.random.default_rng(3))


@pytest.fixture(scope="module")
def walked(tmp_path_factory: pytest.TempPathFactory, athlete: Robot,
           springs: Springs) -> Callable[[str], Walked]:
    tmp = tmp_path_factory.mktemp("walks")
    done: dict[str, Walked] = {}

    def get(name: str) -> Walked:
        if name not in done:
            spec = VARIANTS[name]
            log, truth, meta = simulated_walk(tmp, name, athlete, spec, springs)
            est = estimate(ingest(log), athlete, springs=springs)
            feet = footfalls_from_estimate(est, walk=name)
            pred = predict_walk(athlete, feet, springs=springs, approaches=("reference", "sway"),
                                workers=1)
            done[name] = Walked(spec, log, truth, meta, springs, feet,
                                [s.leg for s in est.steps], pred)
        return done[name]

    return get


def _true_lift_peaks(w: Walked) -> list[float]:
    """Truth: max torque ratio over the loaded legs' joints at the end of each lift (the
    stepping foot just off the ground, the planner's lift waypoint)."""
    rows = [int(np.searchsorted(w.truth.t, m["t_end"])) for m in w.meta["moves"]
            if m["kind"] == "lift"]
    return [float(np.where(np.repeat(w.truth.in_contact[i], 6), w.truth.tau_ratio[i],
                           -1.0).max()) for i in rows]


@pytest.mark.parametrize("name", list(VARIANTS))
def test_every_step_is_predicted_and_sway_is_no_worse(walked: Callable[[str], Walked],
                                                      name: str) -> None:
    w = walked(name)
    assert w.legs_found == list(w.spec.legs)  # the estimate found the walk's steps
    sched = [s.schedule for s in w.pred.step_schedules]
    assert sched and all(s in ("rule", "logged") for s in sched), w.pred.step_schedules
    if name in NEEDS_LOG:
        assert "logged" in sched
        assert all("rule unreachable" in s.reason for s in w.pred.step_schedules
                   if s.schedule == "logged")
    ref = step_peaks_from_moves(w.pred.approaches["reference"].moves)
    sway = step_peaks_from_moves(w.pred.approaches["sway"].moves)
    assert sorted(ref) == sorted(sway) == list(range(1, len(w.spec.legs) + 1))
    for k in ref:
        assert sway[k]["peak"] <= ref[k]["peak"] + 1e-9, (k, sway[k], ref[k])


@pytest.mark.parametrize("name", list(VARIANTS))
def test_costs_at_the_logged_poses_are_the_truth(walked: Callable[[str], Walked],
                                                 name: str) -> None:
    """The commanded pose recovered from the log at each lift is the plan's (1 mm, 0.05 deg;
    un-sagging the logged pose rigidly, :func:`pipeline.statics.sag.presag_pose`, left up to
    7 mm), and the planner's cost there (true springs) is the truth's torque ratio within a
    point; on the steps the reference gait walks at the logged pose, so is its own lift
    cost."""
    w = walked(name)
    true_peak = _true_lift_peaks(w)
    moves = w.meta["plan"]["moves"]
    plan_lifts = [m for m in moves if m["kind"] == "lift"]
    plan_plants = [m for m in moves if m["kind"] == "plant"]
    for st, lift, plant in zip(w.feet.steps, plan_lifts, plan_plants, strict=True):
        for got, want in ((st.base_pose_commanded, lift["start"]["base_pose"]),
                          (st.base_pose_commanded_at_plant, plant["goal"]["base_pose"])):
            assert np.abs(got[:3] - np.array(want[:3])).max() < 1e-3
            rot = Rotation.from_quat(got[3:]) * Rotation.from_quat(want[3:]).inv()
            assert np.degrees(rot.magnitude()) < 0.05
    logged = w.pred.logged_lifts
    assert logged is not None
    got = np.array([r["max_tau_ratio"] for r in logged])
    np.testing.assert_allclose(got, true_peak, atol=POINT)
    lift_cost = {m["step"]: m["max_tau_ratio"] for m in w.pred.approaches["reference"].moves
                 if m["kind"] == "lift"}
    plan = w.pred.prediction.approaches["reference"].plan
    clearance = {m.step: float(m.goal.lift_m.max()) for m in plan.moves if m.kind == "lift"}
    for st in w.feet.steps:  # the swing clearance the log shows is the plan's
        assert st.lift_height_m == pytest.approx(w.spec.lift_m, abs=2e-3)
    for s in w.pred.step_schedules:
        if s.schedule == "logged":  # walked as logged: its poses and its clearance
            assert lift_cost[s.step] == pytest.approx(true_peak[s.step - 1], abs=POINT)
            assert clearance[s.step] == w.feet.steps[s.step - 1].lift_height_m


def test_swaylab_run_on_the_issue_walk_is_complete(walked: Callable[[str], Walked],
                                                   tmp_path: Path) -> None:
    """The issue's walk (3 steps, legs 4 5 6, 0.3 m, shifted 1/6 step before each lift, hip and
    knee pitch 45 deg) lost its whole prediction and exited 1; now exit 0, complete, each step
    with its body schedule and reason in results.json and the report."""
    w = walked("issue_pitch45_shift_before")
    sp = tmp_path / "springs.toml"
    sp.write_text(springs_file_text(w.springs))
    out = tmp_path / "out"
    code = main(["run", "--springs", str(sp), "--reference", str(w.log), "-o", str(out),
                 "--approaches", "reference,sway", "--capacity", "none"])
    assert code == 0
    doc = json.loads((out / "results.json").read_text())
    assert doc["complete"] is True and doc["failures"] == []
    walk = doc["reference"]
    assert walk["status"] == "ok" and walk["prediction"]["n_steps_predicted"] == 3
    steps = walk["steps"]
    by_step = {s.step: s for s in w.pred.step_schedules}
    for s in steps:
        assert s["predicted_reference_peak"] is not None
        assert s["predicted_sway_peak"] <= s["predicted_reference_peak"] + 1e-9
        assert s["body_schedule"] == by_step[s["step"]].schedule
        assert s["body_schedule_reason"] == by_step[s["step"]].reason
    logged = [s for s in steps if s["body_schedule"] == "logged"]
    assert logged
    html = (out / "report.html").read_text()
    assert "body schedule" in html and "INCOMPLETE" not in html
    assert f"step {logged[0]['step']}, leg {logged[0]['leg']}: at the logged pose" in html
    csv = (out / "steps.csv").read_text().splitlines()
    assert "body_schedule" in csv[0].split(",")
