"""Sway on a slope where the reference plan has moves a leg cannot reach (issue 20): the 10 deg
ATHLETE walk completes, sway's infeasible moves are ones the reference cannot reach either (same
reason, a subset of its legs), its feasible peak is below the reference's, every feasible sway
waypoint's feet are on their targets (FK), and an optimum whose pose cannot reach is backed off
to the reference pose of its step (on flat ground, a reference pose that cannot reach still
raises)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from pipeline.cli.main import main
from pipeline.gait.errors import GaitPlanningError
from pipeline.gait.predict import Prediction, Scenario, predict
from pipeline.gait.skeleton import GaitPlan
from pipeline.gait.slope import Slope
from pipeline.gait.sway import repair_sway_plan
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import default_robot

SCENARIO = Scenario(slope=Slope.from_degrees(10.0), approaches=("reference", "sway"),
                    with_tolerances=False, workers=2)


@pytest.fixture(scope="module")
def pred() -> Prediction:
    return predict(default_robot(), SCENARIO)


def _ref_move_reaching(ref: GaitPlan, sway: GaitPlan, i: int) -> int | None:
    """Index of the reference move whose goal is the reference waypoint of sway move ``i``'s
    goal: the same step's lift, swing or plant; for a shift, the move ending at the reference
    step's lift pose (None: the start); for the final shift, the reference's last move."""
    mv = sway.moves[i]
    if i == len(sway.moves) - 1:
        return len(ref.moves) - 1
    if mv.kind != "shift":
        return next(m.index for m in ref.moves if m.step == mv.step and m.kind == mv.kind)
    lift = next(m for m in ref.moves if m.step == mv.step and m.kind == "lift")
    return lift.index - 1 if lift.index > 0 else None


def test_10deg_sway_infeasible_only_where_the_reference_cannot_reach(pred: Prediction) -> None:
    ref, sway = pred.approaches["reference"], pred.approaches["sway"]
    assert pred.slope is not None
    ref_legs = {m["index"]: set(m["unreachable_legs"])
                for m in pred.slope["approaches"]["reference"]["moves"]}
    sway_bad = [m for m in sway.cost.moves if m.infeasible]
    assert sway_bad, "the 10 deg walk's final pose is beyond leg 3's reach for both gaits"
    named = {o.step for o in sway.optima if o.status == "backed_off"}
    for c in sway_bad:
        mv = sway.plan.moves[c.index]
        k = _ref_move_reaching(ref.plan, sway.plan, c.index)
        legs = set(pred.slope["approaches"]["sway"]["moves"][c.index]["unreachable_legs"])
        if mv.step in named:
            continue
        assert k is not None and ref.cost.moves[k].infeasible, (c.index, c.label)
        assert c.reason == f"leg(s) {sorted(legs)} cannot reach their targets on the slope " \
            "(full extension or a joint limit)"
        assert legs <= ref_legs[k], (c.index, legs, ref_legs[k])
    assert len(sway_bad) < sum(m.infeasible for m in ref.cost.moves)
    # the thesis' claim on slopes: sway lowers the peak (over the feasible moves)
    assert np.isfinite(sway.peak) and sway.peak < ref.peak
    assert any("sway:" in w and "infeasible" in w for w in pred.warnings)


def test_10deg_sway_feasible_waypoints_reach_their_targets(pred: Prediction) -> None:
    """The feet of every feasible sway move's goal are on their footfalls (forward
    kinematics of the plan's joint angles at its body pose, the tire bottom under the
    ankle), within 1e-6 m."""
    heavy = default_robot(pred.scenario.payload)
    sway = pred.approaches["sway"]
    good = [mv for mv, c in zip(sway.plan.moves, sway.cost.moves, strict=True)
            if not c.infeasible]
    kin = leg_kinematics(heavy, np.array([m.goal.base_pose for m in good]),
                         np.array([m.goal.q_rad for m in good]), jacobians=False,
                         gravity=False)
    target = np.array([m.goal.contacts_world_m for m in good])
    err = np.linalg.norm(kin.contact_world_m - target, axis=-1)
    assert err.max() < 1e-6


def test_cli_10deg_reference_and_sway_complete(tmp_path: Path,
                                               capsys: pytest.CaptureFixture) -> None:
    code = main(["predict", "-o", str(tmp_path / "p"), "--slope-deg", "10", "--approaches",
                 "reference,sway", "--no-tolerances", "--no-plots"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "error" not in err and "WARNING: sway:" in err
    doc = json.loads((tmp_path / "p" / "prediction.json").read_text())
    assert set(doc["approaches"]) == {"reference", "sway"}


def test_unreachable_optimum_backed_off_to_the_reference_pose(pred: Prediction) -> None:
    """Step 3's optimum moved 0.4 m up: the downhill legs cannot reach their footfalls from
    there, so the step keeps its reference pose (status backed_off, zero offset, the
    reference's cost) and the plan matches the one from the untouched optima elsewhere."""
    heavy = default_robot(pred.scenario.payload)
    sc, ref = pred.scenario, pred.reference
    sway = pred.approaches["sway"]
    up = np.array([0.0, 0.0, 0.4, 0.0, 0.0, 0.0])
    optima = [dataclasses.replace(o, offset=o.offset + up) if o.step == 3 else o
              for o in sway.optima]
    plan, out = repair_sway_plan(heavy, ref, optima, sc.granularity, sc.dofs, sc.ssm_m,
                                 allow_unreachable=True)
    o3 = next(o for o in out if o.step == 3)
    assert o3.status == "backed_off" and "cannot reach" in o3.reason
    assert np.all(o3.offset == 0.0) and o3.cost_opt == o3.cost_ref
    lift = next(m for m in ref.moves if m.step == 3 and m.kind == "lift")
    at3 = next(m for m in plan.moves if m.step == 3 and m.kind == "lift")
    np.testing.assert_allclose(at3.start.base_pose, lift.start.base_pose, atol=1e-12)
    others = {(o.step, o.waypoint): o.offset for o in sway.optima if o.step != 3}
    assert all(np.array_equal(o.offset, others[(o.step, o.waypoint)])
               for o in out if o.step != 3 and o.status != "backed_off")
    # without the slope's leave (flat-ground callers) a reference pose that cannot reach
    # (this walk's final pose) is an error, not a silent plan
    with pytest.raises(GaitPlanningError, match="even at the reference pose"):
        repair_sway_plan(heavy, ref, list(sway.optima), sc.granularity, sc.dofs, sc.ssm_m)
