"""Prediction over logged footfalls: a swaylab plan's footfalls reproduce its body poses and
costs; a walk swaylab did not plan (3 steps, another leg order, another standing height and
heading) gives balanced forces and plans within the joint limits."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.gait.errors import FootfallsError
from pipeline.gait.evaluate import evaluate_plan
from pipeline.gait.footfalls import (
    StepFootfall,
    WalkFootfalls,
    predict_walk,
    walk_footfalls_from_plan,
)
from pipeline.gait.predict import Scenario, predict
from pipeline.gait.reference import check_plan, plan_reference_gait
from pipeline.gait.skeleton import GaitPlan
from pipeline.gait.walkref import reference_plan_for_walk
from pipeline.robot.ik import solve_ik
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.robot.poses import driving_pose, symmetric_footprint
from pipeline.robot.rotations import pose_from_rpy
from pipeline.simulate.plans import first_steps
from pipeline.simulate.truth import read_truth
from pipeline.statics.pose import pose_statics
from pipeline.statics.pseudoinverse import grasp_matrix
from pipeline.statics.springs import KGF_N, Springs


@pytest.mark.parametrize(("distance", "truncate"), [(1.2, None), (5.0, 8), (5.0, 3)])
def test_plan_footfalls_give_back_the_planners_body_poses(athlete: Robot, distance: float,
                                                          truncate: int | None) -> None:
    plan = plan_reference_gait(athlete, distance_m=distance)
    if truncate is not None:  # the sample logs' case: the first steps of a longer walk
        plan = first_steps(plan, truncate)
    walk = walk_footfalls_from_plan(plan)
    again, sched = reference_plan_for_walk(athlete, walk)
    assert sched.residual_m < 1e-9
    assert [m.label for m in again.moves] == [m.label for m in plan.moves]
    for a, b in zip(plan.moves, again.moves, strict=True):
        np.testing.assert_allclose(b.goal.base_pose, a.goal.base_pose, atol=1e-9)
        np.testing.assert_allclose(b.goal.q_rad, a.goal.q_rad, atol=1e-9)


def test_predict_walk_reproduces_the_plans_costs(athlete: Robot) -> None:
    approaches = ("reference", "sway", "tangential_lp")
    plan = plan_reference_gait(athlete, distance_m=1.2)
    got = predict_walk(athlete, walk_footfalls_from_plan(plan), approaches=approaches,
                       workers=1)
    ref_cost = evaluate_plan(athlete, plan, "zero_interaction")
    lp_cost = evaluate_plan(athlete, plan, "lp_tangential")
    for name, cost in (("reference", ref_cost), ("tangential_lp", lp_cost)):
        moves = got.approaches[name].moves
        assert len(moves) == len(cost.moves)
        for m, c in zip(moves, cost.moves, strict=True):
            assert m["max_tau_ratio"] == pytest.approx(c.max_ratio, abs=1e-9)
            j = athlete.joint_names.index(m["critical_joint"])  # ties in symmetric poses
            assert c.tau_ratio[j] == pytest.approx(c.max_ratio, abs=1e-9)
        assert got.approaches[name].peak == pytest.approx(cost.peak, abs=1e-9)
    planned = predict(athlete, Scenario(distance_m=1.2, payload_kg=0.0, approaches=("sway",),
                                        workers=1))
    assert got.approaches["sway"].peak == pytest.approx(planned.approaches["sway"].peak,
                                                        abs=1e-9)
    # the logged lift poses (here the planner's) cost what the reference lift moves cost
    assert got.logged_lifts is not None
    ref_lifts = [c for c in ref_cost.moves if c.kind == "lift"]
    for row, c in zip(got.logged_lifts, ref_lifts, strict=True):
        assert not row["infeasible"] and row["step"] == c.step
        assert row["max_tau_ratio"] == pytest.approx(c.max_ratio, abs=1e-9)
    # per-step peaks are the maxima of the moves of the step
    for st in got.approaches["reference"].steps:
        vals = [m["max_tau_ratio"] for m in got.approaches["reference"].moves
                if m["step"] == st["step"]]
        assert st["peak_tau_ratio"] == pytest.approx(max(vals))
    json.dumps(got.to_dict(), allow_nan=False)


def _odd_walk(robot: Robot) -> WalkFootfalls:
    """3 steps, legs 2, 5, 3, body 1.85 m high and yawed 20 deg, feet moved 0.22 m along a
    heading 20 deg off the body's x (no face)."""
    yaw = np.radians(20.0)
    base = pose_from_rpy(np.array([[0.3, -0.2, 1.85]]), np.array([[0.0, 0.0, yaw]]))[0]
    feet = symmetric_footprint(robot, 1.55)
    rot = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    feet = feet @ rot.T + np.array([0.3, -0.2, 0.0])
    heading = yaw + np.radians(20.0)
    d = np.array([np.cos(heading), np.sin(heading), 0.0])
    steps = tuple(StepFootfall(leg=leg, contact_world_m=feet[leg - 1] + 0.22 * d)
                  for leg in (2, 5, 3))
    return WalkFootfalls(initial_base_pose=base, initial_contacts_world_m=feet, steps=steps)


@pytest.mark.parametrize("springs", [None, "per_foot"])
def test_walk_swaylab_did_not_plan_balances_and_keeps_limits(athlete: Robot,
                                                              springs: str | None) -> None:
    walk = _odd_walk(athlete)
    k = np.array([3.2, 3.9, 4.6, 4.1, 3.5, 4.8]) * KGF_N * 1e3
    sp = None if springs is None else Springs.create(6, 0.7 * k, 0.7 * k, k)
    got = predict_walk(athlete, walk, springs=sp, payload_kg=50.0, workers=1)
    pred = got.prediction
    heavy = athlete.with_payload(50.0)
    assert not got.warnings and got.logged_lifts is None  # no logged poses given
    ref = pred.reference
    assert ref.n_steps == 3 and [m.leg for m in ref.moves if m.kind == "lift"] == [2, 5, 3]
    assert all(abs(m.goal.base_pose[2] - 1.85) < 1e-12 for m in ref.moves)
    for name, a in pred.approaches.items():
        # the given footfalls are kept by every approach
        plants = [m for m in a.plan.moves if m.kind == "plant"]
        for m, st in zip(plants, walk.steps, strict=True):
            np.testing.assert_allclose(m.goal.contacts_world_m[st.leg - 1], st.contact_world_m,
                                       atol=1e-12)
        checks = check_plan(heavy, a.plan)
        assert max(c.limit_violation_rad for c in checks) == 0.0, name
        assert min(c.min_ssm_m for c in checks) > 0.0, name
        # forces balance the weight at the pose they were costed at (kinematics recomputed)
        for mv, cost in zip(a.plan.moves, a.cost.moves, strict=True):
            assert not cost.infeasible
            kin = leg_kinematics(heavy, cost.base_pose, mv.goal.q_rad[None])
            g = grasp_matrix(kin.contact_world_m, kin.com_world_m)[0]
            res = g @ cost.forces_world_n.ravel() - np.array([0, 0, heavy.weight_n, 0, 0, 0])
            assert np.abs(res[:3]).max() < 1e-6 * heavy.weight_n, name
            # moments: the spring model's contact points are the unsagged ones moved rigidly;
            # the kinematic ones of the sagged pose differ by r (R - I) z, R the sag rotation
            tilt = (Rotation.from_quat(cost.base_pose[3:])
                    * Rotation.from_quat(mv.goal.base_pose[3:]).inv()).magnitude()
            bound = heavy.weight_n * (1.01 * heavy.wheel_radius_m * tilt + 1e-6)
            assert np.abs(res[3:]).max() < bound, name
            assert np.all(cost.forces_world_n[~cost.loaded] == 0.0)
    # the reference costs are the statics of its poses (independent recomputation)
    ref_cost = pred.approaches["reference"].cost
    q = np.array([m.goal.q_rad for m in ref.moves])
    base = np.array([m.goal.base_pose for m in ref.moves])
    loaded = np.array([m.goal.lift_m <= 0 for m in ref.moves])
    st = (pose_statics(heavy, base, q, loaded=loaded) if sp is None else
          pose_statics(heavy, base, q, springs=sp, lift_m=np.where(loaded, 0.0, np.inf)))
    np.testing.assert_allclose([m.max_ratio for m in ref_cost.moves], st.max_ratio, atol=1e-9)
    tol = got.approaches["sway"].tolerances
    assert tol is not None and len(tol["per_step"]) == 3 and tol["min_bump_mm"] > 0
    peak_step = pred.approaches["sway"].cost.peak_move.step
    assert tol["at_peak_step"]["step"] == peak_step
    # bump = tolerable f_z increase / k_z of the leg that sets it (thesis eq. 5.13)
    k_z = (sp or Springs.uniform(6)).k_zz_n_per_m
    for row in tol["per_step"]:
        lift = next(m for m in pred.approaches["sway"].cost.moves
                    if m.step == row["step"] and m.kind == "lift")
        t = lift.tolerances
        legs = list(np.flatnonzero(lift.loaded) + 1)
        i = legs.index(row["bump_mm_leg"])
        assert row["bump_mm"] == pytest.approx(1e3 * t.delta_fz_n[i] / k_z[legs[i] - 1])


def test_bad_walks_are_typed_errors(athlete: Robot) -> None:
    base, q0 = driving_pose(athlete)
    feet = symmetric_footprint(athlete)
    with pytest.raises(FootfallsError, match="leg 7 does not exist"):
        predict_walk(athlete, WalkFootfalls(base, feet, (StepFootfall(7, feet[0]),)))
    with pytest.raises(FootfallsError, match="no steps"):
        predict_walk(athlete, WalkFootfalls(base, feet, ()))
    with pytest.raises(FootfallsError, match="step 1"):
        predict_walk(athlete, WalkFootfalls(base, feet, (StepFootfall(1, feet[0] + 3.0),)))
    assert solve_ik(athlete, base, feet[None], q0).shape == (1, 36)


SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"


@pytest.mark.parametrize("name", ["walk_reference.mcap", "walk_sway.mcap"])
def test_costs_at_logged_poses_match_the_simulators_truth(athlete: Robot, name: str) -> None:
    """The sample logs' footfalls and their true (sagged) body poses at every lift, with the
    true springs: each step's predicted cost at its logged pose equals the truth's torque ratio
    there; for the reference walk so do the reference approach's lift moves."""
    truth, meta = read_truth(SAMPLES / name)
    plan = GaitPlan.from_dict(meta["plan"])
    k = meta["springs"]
    springs = Springs.create(6, np.array(k["k_xx"]), np.array(k["k_yy"]), np.array(k["k_zz"]))
    rows = [int(np.searchsorted(truth.t, m["t_end"])) for m in meta["moves"]
            if m["kind"] == "lift"]  # the first still sample with the foot lifted
    walk = walk_footfalls_from_plan(plan)
    walk = dataclasses.replace(walk, steps=tuple(
        dataclasses.replace(st, base_pose_logged=truth.base_pose[i], base_pose_commanded=None)
        for st, i in zip(walk.steps, rows, strict=True)))
    got = predict_walk(athlete, walk, springs=springs, approaches=("reference",), workers=1,
                       with_tolerances=False)
    true_peak = [float(np.where(np.repeat(truth.in_contact[i], 6), truth.tau_ratio[i], -1).max())
                 for i in rows]
    assert got.logged_lifts is not None
    np.testing.assert_allclose([r["max_tau_ratio"] for r in got.logged_lifts], true_peak,
                               atol=1e-6)
    if meta["gait"] == "reference":
        lifts = [m["max_tau_ratio"] for m in got.approaches["reference"].moves
                 if m["kind"] == "lift"]
        np.testing.assert_allclose(lifts, true_peak, atol=1e-6)
