"""Per-step body schedules over logged footfalls: the rule where it reaches, the log's pose where
not, a step nothing reaches left out alone; and the sway gait never costlier than the reference
on a step. Walks from hand-made plans (tests/_walks.py: IK only, no gait planner)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.gait.errors import FootfallsError, NoPredictableStepError
from pipeline.gait.evaluate import evaluate_plan
from pipeline.gait.footfalls import predict_walk, walk_footfalls_from_plan
from pipeline.gait.predict import Scenario, predict_plan
from pipeline.gait.reference import check_plan
from pipeline.gait.steppeaks import step_peaks_from_moves, sway_no_worse, worse_steps
from pipeline.gait.sway import repair_sway_plan
from pipeline.gait.walkfootfalls import WalkFootfalls
from pipeline.robot.model import Robot
from pipeline.statics.pose import pose_statics
from pipeline.statics.springs import Springs
from tests._walks import WalkSpec, walk_plan

ORDER = WalkSpec(legs=(3, 1, 5), step_m=0.25, stance="pitch45")
"""Step 2 (leg 1) is out of the rule's reach (the body must shift first, as the plan does)."""


@pytest.fixture(scope="module")
def order_walk(athlete: Robot) -> WalkFootfalls:
    return walk_footfalls_from_plan(walk_plan(athlete, ORDER))


def test_the_rule_where_it_reaches_the_log_where_not(athlete: Robot,
                                                     order_walk: WalkFootfalls) -> None:
    got = predict_walk(athlete, order_walk, approaches=("reference",), workers=1,
                       with_tolerances=False)
    sched = got.step_schedules
    assert [s.schedule for s in sched] == ["rule", "logged", "rule"]
    assert "rule unreachable" in sched[1].reason and "leg 1" in sched[1].reason
    plan = got.prediction.approaches["reference"].plan
    # the logged step is walked at the plan's commanded pose, the others at the rule's
    lift2 = next(m for m in plan.moves if m.kind == "lift" and m.step == 2)
    np.testing.assert_allclose(lift2.goal.base_pose, order_walk.steps[1].base_pose_commanded,
                               atol=1e-12)
    lift1 = next(m for m in plan.moves if m.kind == "lift" and m.step == 1)
    np.testing.assert_allclose(lift1.goal.base_pose, order_walk.initial_base_pose, atol=1e-12)
    checks = check_plan(athlete, plan)  # every move executable, in limits, statically stable
    assert max(c.limit_violation_rad for c in checks) == 0.0
    assert min(c.min_ssm_m for c in checks) > 0.0
    # the reference's lift cost at the logged pose is the statics of that pose
    st = pose_statics(athlete, lift2.goal.base_pose, lift2.goal.q_rad[None],
                      loaded=(lift2.goal.lift_m <= 0)[None])
    cost = next(m for m in got.approaches["reference"].moves
                if m["kind"] == "lift" and m["step"] == 2)
    assert cost["max_tau_ratio"] == pytest.approx(float(st.max_ratio[0]), abs=1e-12)


def test_a_step_nothing_reaches_is_marked_alone(athlete: Robot,
                                                order_walk: WalkFootfalls) -> None:
    steps = list(order_walk.steps)
    bad = np.array(steps[1].base_pose_commanded, float)
    bad[2] += 0.5  # a pose no leg reaches the ground from
    steps[1] = dataclasses.replace(steps[1], base_pose_commanded=bad)
    walk = dataclasses.replace(order_walk, steps=tuple(steps))
    got = predict_walk(athlete, walk, approaches=("reference", "sway"), workers=1,
                       with_tolerances=False)
    assert [s.schedule for s in got.step_schedules] == ["rule", "unreachable", "rule"]
    reason = got.step_schedules[1].reason
    assert "rule unreachable" in reason and "logged pose unreachable" in reason
    assert got.n_predicted == 2
    for name in ("reference", "sway"):
        rows = got.approaches[name].steps
        assert [r["step"] for r in rows] == [1, 2, 3]
        assert np.isnan(rows[1]["peak_tau_ratio"]) and rows[1]["schedule"] == "unreachable"
        assert all(np.isfinite(r["peak_tau_ratio"]) for r in (rows[0], rows[2]))
        assert {m["step"] for m in got.approaches[name].moves} == {1, 3}
    ref = step_peaks_from_moves(got.approaches["reference"].moves)
    sway = step_peaks_from_moves(got.approaches["sway"].moves)
    assert sorted(ref) == sorted(sway) == [1, 3]
    assert all(sway[k]["peak"] <= ref[k]["peak"] + 1e-9 for k in ref)
    # step 3 starts afresh at its own pose: its footfalls are the walk's after step 2
    plan = got.prediction.approaches["reference"].plan
    lift3 = next(m for m in plan.moves if m.kind == "lift" and m.step == 3)
    np.testing.assert_allclose(lift3.start.contacts_world_m[0], walk.steps[1].contact_world_m)
    assert got.logged_lifts is not None and got.logged_lifts[1]["infeasible"]


def test_a_walk_with_no_predictable_step_says_why(athlete: Robot,
                                                  order_walk: WalkFootfalls) -> None:
    never = dataclasses.replace(order_walk.steps[1], contact_world_m=np.full(3, np.nan))
    walk1 = dataclasses.replace(order_walk, steps=(never,))  # leg 1 lifted, never planted
    with pytest.raises(NoPredictableStepError, match=r"no step .* predicted: step 1 \(leg 1\)"
                                                     ".*never shows the foot planted") as exc:
        predict_walk(athlete, walk1, approaches=("reference",), workers=1)
    assert isinstance(exc.value, FootfallsError)
    assert [s.schedule for s in exc.value.schedules] == ["unreachable"]


def test_sway_is_kept_no_worse_than_the_reference_per_step(athlete: Robot) -> None:
    """A sway result whose optima are turned the wrong way (costlier than the reference on
    some steps, with springs) is put back at the reference poses step by step until no step
    costs more."""
    plan = walk_plan(athlete, WalkSpec(legs=(6, 5, 4), step_m=0.3))
    ref_plan = predict_walk(athlete, walk_footfalls_from_plan(plan), approaches=("reference",),
                            workers=1, with_tolerances=False).prediction.reference
    k = np.array([3.4, 4.6, 3.9, 4.2, 3.1, 4.8]) * 9806.65
    sc = Scenario(payload_kg=0.0, springs=Springs.create(6, 0.7 * k, 0.7 * k, k),
                  approaches=("reference", "sway"), workers=1, with_tolerances=False)
    pred = predict_plan(athlete, ref_plan, sc)
    ref_cost = pred.approaches["reference"].cost
    sway = pred.approaches["sway"]
    flipped = [dataclasses.replace(o, offset=-o.offset) for o in sway.optima]
    bad_plan, bad_opt = repair_sway_plan(athlete, ref_plan, flipped, "lift", sc.dofs,
                                         pred.scenario.ssm_m)
    bad = dataclasses.replace(sway, plan=bad_plan, optima=tuple(bad_opt),
                              cost=evaluate_plan(athlete, bad_plan, "springs",
                                                 springs=sc.springs, with_tolerances=False))
    assert worse_steps(ref_cost, bad.cost)  # the test can fail: the flipped sway is worse
    fixed = sway_no_worse(athlete, ref_plan, ref_cost, bad, sc)
    assert worse_steps(ref_cost, fixed.cost) == []
    assert any(o.status == "reference" and "reference pose" in o.reason for o in fixed.optima)
    assert worse_steps(ref_cost, sway_no_worse(athlete, ref_plan, ref_cost, sway, sc).cost) == []
