"""Reference gait: gait formula, skeleton invariants, stability, bad input (thesis ch. 3)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pipeline.gait import GaitPlan, check_plan, plan_reference_gait
from pipeline.gait.errors import GaitPlanningError
from pipeline.gait.formula import gait_formula, step_sequence
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.robot.poses import hip_azimuths_rad


@pytest.fixture(scope="module")
def plan(athlete: Robot) -> GaitPlan:
    return plan_reference_gait(athlete)


def test_reverse_wave_formula_matches_eq_3_10(athlete: Robot) -> None:
    seq = step_sequence(hip_azimuths_rad(athlete), 0.0, "reverse_wave")
    assert seq == (6, 5, 4, 1, 2, 3)
    g = gait_formula(seq)
    assert g.beta == pytest.approx(5 / 6)
    assert np.allclose(g.phi, [0, 1 / 6, 1 / 3, -1 / 6, -1 / 3, -1 / 2])
    assert g.sequence == seq
    # wave: each side rear to front, right side first
    assert step_sequence(hip_azimuths_rad(athlete), 0.0, "wave") == (4, 5, 6, 3, 2, 1)
    # face 4 (-x): the pattern rotates by three legs
    assert step_sequence(hip_azimuths_rad(athlete), np.pi, "reverse_wave") == (3, 2, 1, 4, 5, 6)


def test_default_scenario_shape(plan: GaitPlan) -> None:
    assert plan.n_steps == 34
    assert len(plan.moves) == 4 * 34
    assert [m.kind for m in plan.moves[:4]] == ["lift", "swing", "plant", "shift"]
    assert [m.leg for m in plan.moves[: 4 * 6 : 4]] == [6, 5, 4, 1, 2, 3]
    assert [m.label for m in plan.moves[:4]] == ["↑6", "→6", "↓6", "↔"]
    # consecutive moves chain: each start is the previous goal
    for a, b in zip(plan.moves[:-1], plan.moves[1:], strict=True):
        assert np.array_equal(a.goal.base_pose, b.start.base_pose)
        assert np.array_equal(a.goal.contacts_world_m, b.start.contacts_world_m)


def test_body_advances_requested_distance_along_heading(plan: GaitPlan) -> None:
    start = plan.moves[0].start.base_pose
    end = plan.moves[-1].goal.base_pose
    assert np.allclose(end[:3] - start[:3], [5.0, 0.0, 0.0], atol=1e-12)
    assert np.allclose(end[3:], start[3:])
    # steady-state shifts are lambda / 6 (eq. 3.11) and steps lambda
    shifts = [m.goal.base_pose[0] - m.start.base_pose[0] for m in plan.moves if m.kind == "shift"]
    assert np.allclose(shifts[6:-1], plan.step_length_m / 6)
    swings = [m for m in plan.moves if m.kind == "swing"]
    for m in swings[12:-6]:
        leg = m.leg - 1
        d = m.goal.contacts_world_m[leg] - m.start.contacts_world_m[leg]
        assert d[0] == pytest.approx(plan.step_length_m)


def test_planted_feet_never_move_and_fk_matches(athlete: Robot, plan: GaitPlan) -> None:
    for m in plan.moves:
        planted = (m.start.lift_m == 0) & (m.goal.lift_m == 0)
        moving = {m.leg - 1} if m.kind in ("lift", "swing", "plant") else set()
        for leg in range(athlete.n_legs):
            if leg in moving:
                continue
            assert planted[leg]
            assert np.array_equal(m.start.contacts_world_m[leg], m.goal.contacts_world_m[leg])
        if m.kind == "shift":
            assert np.all(m.goal.lift_m == 0)
    wps = plan.waypoints()
    base = np.array([w.base_pose for w in wps])
    q = np.array([w.q_rad for w in wps])
    kin = leg_kinematics(athlete, base, q, jacobians=False, gravity=False)
    want = np.array([w.contacts_world_m for w in wps])
    assert np.abs(kin.contact_world_m - want).max() < 1e-9
    lifted = np.array([w.lift_m for w in wps])
    assert np.allclose(want[..., 2], lifted)


def test_every_move_stable_and_within_limits(athlete: Robot, plan: GaitPlan) -> None:
    checks = check_plan(athlete, plan)
    assert len(checks) == len(plan.moves)
    assert min(c.min_ssm_m for c in checks) > 0.1
    assert max(c.limit_violation_rad for c in checks) == 0.0
    q = np.array([w.q_rad for w in plan.waypoints()])
    assert np.all(q >= athlete.q_min_rad - 1e-12) and np.all(q <= athlete.q_max_rad + 1e-12)


def test_json_round_trip(plan: GaitPlan) -> None:
    again = GaitPlan.from_dict(json.loads(json.dumps(plan.to_dict())))
    assert again.sequence == plan.sequence and len(again.moves) == len(plan.moves)
    assert again.moves[7].label == plan.moves[7].label
    assert np.array_equal(again.moves[9].goal.q_rad, plan.moves[9].goal.q_rad)
    assert again.distance_m == plan.distance_m


def test_other_heading_and_short_distance(athlete: Robot) -> None:
    p = plan_reference_gait(athlete, distance_m=0.5, face=2)
    d = p.moves[-1].goal.base_pose[:3] - p.moves[0].start.base_pose[:3]
    assert np.allclose(d, 0.5 * np.array([np.cos(np.pi / 3), np.sin(np.pi / 3), 0.0]))
    assert p.sequence == (1, 6, 5, 2, 3, 4)
    p2 = plan_reference_gait(athlete, distance_m=1.0, n_steps=8)
    assert p2.n_steps == 8
    assert p2.moves[-1].goal.base_pose[0] == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"distance_m": 0.0}, "distance must be > 0"),
     ({"distance_m": -1.0}, "distance must be > 0"),
     ({"step_length_m": 3.0, "distance_m": 2.0}, "unreachable"),
     ({"face": 7}, "face 7"),
     ({"sequence": (1, 2, 3)}, "every leg"),
     ({"lift_height_m": 0.0}, "lift height")],
)
def test_bad_requests_raise_clear_errors(athlete: Robot, kwargs: dict, match: str) -> None:
    with pytest.raises(GaitPlanningError, match=match):
        plan_reference_gait(athlete, **kwargs)


def test_thesis_scenario_reference_peaks_at_the_thesis_103_percent(athlete: Robot) -> None:
    """The default payload is calibrated so the thesis scenario's reference gait peaks at the
    thesis' 103 % (Fig. 6.18): the ATHLETE defaults of the any-robot planner keep it."""
    from pipeline.gait.evaluate import evaluate_plan
    from pipeline.gait.predict import DEMO_PAYLOAD_KG

    heavy = athlete.with_payload(DEMO_PAYLOAD_KG)
    plan = plan_reference_gait(heavy)
    assert plan.n_steps == 34 and plan.sequence == (6, 5, 4, 1, 2, 3)
    cost = evaluate_plan(heavy, plan, "zero_interaction", with_tolerances=False)
    assert cost.peak == pytest.approx(1.03, abs=5e-4)
