"""Sway optimisation (thesis ch. 4): optimum no worse than the reference, feasible, footfalls
kept, independent re-evaluation, analytic = finite-difference optimum, bad DOF subsets."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.gait import GaitPlan, check_plan, plan_reference_gait
from pipeline.gait.errors import OptimisationError
from pipeline.gait.stepproblem import offset_pose
from pipeline.gait.sway import (
    FEAS_TOL,
    SwayResult,
    feasibility,
    optimise_step,
    optimise_sway,
    step_problems,
)
from pipeline.gait.swaylp import optimise_step_lp
from pipeline.robot.model import Robot
from pipeline.statics.pose import pose_statics

STEPS = [1, 2, 3, 4, 5, 6]


@pytest.fixture(scope="module")
def ref(athlete: Robot) -> GaitPlan:
    return plan_reference_gait(athlete, distance_m=1.5)


@pytest.fixture(scope="module")
def sway(athlete: Robot, ref: GaitPlan) -> SwayResult:
    return optimise_sway(athlete, ref, steps=STEPS)


def test_optimum_no_worse_than_reference_and_feasible(athlete: Robot, ref: GaitPlan,
                                                      sway: SwayResult) -> None:
    assert [o.step for o in sway.optima] == STEPS
    improved = 0
    for o in sway.optima:
        assert o.cost_opt <= o.cost_ref + 1e-12
        prob = step_problems(athlete, ref, o.step, ("x", "y", "yaw"), "lift", 0.05)[0]
        e = prob.evaluate(o.offset[list(prob.dof_idx)])
        assert feasibility(e) >= -FEAS_TOL
        improved += o.cost_opt < o.cost_ref - 0.01
        # independent check: the foundation's statics at the optimal pose and its IK
        lift = next(m for m in sway.plan.moves if m.step == o.step and m.kind == "lift")
        st = pose_statics(athlete, lift.goal.base_pose, lift.goal.q_rad,
                          loaded=lift.goal.lift_m <= 0)
        assert float(st.max_ratio[0]) == pytest.approx(o.cost_opt, abs=1e-9)
    assert improved >= 4  # sway lowers most steps' lift cost


def test_sway_plan_keeps_footfalls_and_is_executable(athlete: Robot, ref: GaitPlan,
                                                     sway: SwayResult) -> None:
    plan = sway.plan
    assert plan.kind == "sway" and plan.n_steps == ref.n_steps
    assert len(plan.moves) == 4 * ref.n_steps + 1
    assert np.array_equal(plan.moves[-1].goal.base_pose, ref.moves[-1].goal.base_pose)
    for kind in ("lift", "swing", "plant"):
        a = [m for m in ref.moves if m.kind == kind]
        b = [m for m in plan.moves if m.kind == kind]
        for ma, mb in zip(a, b, strict=True):
            assert ma.leg == mb.leg
            assert np.array_equal(ma.goal.contacts_world_m, mb.goal.contacts_world_m)
    # body pose of each step = reference pose + optimal offset; the shift moves it there
    for o in sway.optima:
        lift = next(m for m in plan.moves if m.step == o.step and m.kind == "lift")
        ref_lift = next(m for m in ref.moves if m.step == o.step and m.kind == "lift")
        assert np.allclose(lift.start.base_pose, offset_pose(ref_lift.start.base_pose, o.offset))
        assert plan.moves[lift.index - 1].kind == "shift"
    checks = check_plan(athlete, plan)
    assert min(c.min_ssm_m for c in checks) > 0.0
    assert max(c.limit_violation_rad for c in checks) == 0.0


def test_analytic_and_finite_difference_sqp_agree(athlete: Robot, ref: GaitPlan) -> None:
    prob = step_problems(athlete, ref, 2, ("x", "y", "yaw"), "lift", 0.05)[0]
    a = optimise_step(prob, 2, "lift", gradient="analytic")
    f = optimise_step(prob, 2, "lift", gradient="fd")
    assert a.status == "optimal"
    assert a.cost_opt == pytest.approx(f.cost_opt, abs=2e-4)
    assert a.cost_opt < a.cost_ref


def test_lift_drop_granularity_gives_two_poses(athlete: Robot, ref: GaitPlan) -> None:
    res = optimise_sway(athlete, ref, steps=[2], granularity="lift_drop")
    assert [o.waypoint for o in res.optima] == ["lift", "drop"]
    swing = next(m for m in res.plan.moves if m.step == 2 and m.kind == "swing")
    ref_lift = next(m for m in ref.moves if m.step == 2 and m.kind == "lift")
    o_l, o_d = res.optima
    base = ref_lift.start.base_pose
    assert np.allclose(swing.start.base_pose, offset_pose(base, o_l.offset))
    assert np.allclose(swing.goal.base_pose, offset_pose(base, o_d.offset))
    assert not np.allclose(o_l.offset, o_d.offset)  # the body moves during the swing


def test_sway_lp_optimum_no_worse_than_lp_at_reference(athlete: Robot, ref: GaitPlan) -> None:
    prob = step_problems(athlete, ref, 3, ("x", "y", "yaw"), "lift", 0.05)[0]
    o = optimise_step_lp(prob, 3, "lift", variant="full")
    assert o.cost_opt <= o.cost_ref + 1e-12
    assert feasibility(prob.evaluate(o.offset[list(prob.dof_idx)])) >= -FEAS_TOL


@pytest.mark.parametrize(("dofs", "match"), [((), "empty"), (("x", "q"), "unknown"),
                                             (("x", "x"), "repeats")])
def test_bad_dof_subsets(athlete: Robot, ref: GaitPlan, dofs: tuple, match: str) -> None:
    with pytest.raises(OptimisationError, match=match):
        optimise_sway(athlete, ref, dofs=dofs, steps=[1])
