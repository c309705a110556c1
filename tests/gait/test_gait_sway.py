"""Sway optimisation (thesis ch. 4): optima re-evaluated with the plain statics and an
independent LP, no better point on a grid around them, feasible, footfalls kept, analytic =
finite-difference optimum, bad DOF subsets."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.gait import GaitPlan, check_plan, plan_reference_gait
from pipeline.gait.errors import OptimisationError
from pipeline.gait.lp import build_lp, solve_lp
from pipeline.gait.stepproblem import offset_pose
from pipeline.gait.sway import (
    FEAS_TOL,
    SwayResult,
    feasibility,
    offset_bounds,
    optimise_step,
    optimise_sway,
    step_problems,
)
from pipeline.gait.swaylp import lp_at, optimise_step_lp
from pipeline.robot.ik import solve_ik
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.statics.pose import pose_statics

STEPS = [1, 2, 3, 4, 5, 6]


@pytest.fixture(scope="module")
def ref(athlete: Robot) -> GaitPlan:
    return plan_reference_gait(athlete, distance_m=1.5)


@pytest.fixture(scope="module")
def sway(athlete: Robot, ref: GaitPlan) -> SwayResult:
    return optimise_sway(athlete, ref, steps=STEPS)


def _near_grid(prob, theta: np.ndarray, half: np.ndarray, n: int = 5) -> list[np.ndarray]:
    """Offsets on an n^D grid of half-widths ``half`` (D,) about ``theta`` (D,), inside the
    optimiser's box."""
    lo, hi = np.array(offset_bounds(prob)).T
    axes = [np.linspace(t - h, t + h, n) for t, h in zip(theta, half, strict=True)]
    pts = np.stack(np.meshgrid(*axes), -1).reshape(-1, len(theta))
    return [p for p in pts if np.all(p >= lo - 1e-12) and np.all(p <= hi + 1e-12)]


def test_optimum_is_the_statics_of_its_pose_and_locally_best(athlete: Robot, ref: GaitPlan,
                                                            sway: SwayResult) -> None:
    assert [o.step for o in sway.optima] == STEPS
    improved = 0
    for o in sway.optima:
        prob = step_problems(athlete, ref, o.step, ("x", "y", "yaw"), "lift", 0.05)[0]
        theta = o.offset[list(prob.dof_idx)]
        assert feasibility(prob.evaluate(theta)) >= -FEAS_TOL
        # independent checks: the foundation's statics (pinv forces, batched kinematics, IK)
        # at the reference lift pose and at the optimal one
        ref_lift = next(m for m in ref.moves if m.step == o.step and m.kind == "lift")
        st_ref = pose_statics(athlete, ref_lift.goal.base_pose, ref_lift.goal.q_rad,
                              loaded=ref_lift.goal.lift_m <= 0)
        assert float(st_ref.max_ratio[0]) == pytest.approx(o.cost_ref, abs=1e-9)
        lift = next(m for m in sway.plan.moves if m.step == o.step and m.kind == "lift")
        st = pose_statics(athlete, lift.goal.base_pose, lift.goal.q_rad,
                          loaded=lift.goal.lift_m <= 0)
        assert float(st.max_ratio[0]) == pytest.approx(o.cost_opt, abs=1e-9)
        improved += o.cost_opt < o.cost_ref - 0.01
        if o.status != "optimal":
            continue
        # no feasible point of a grid around the optimum (+-2 cm, +-1 deg) is better
        best = min((float(np.abs(e.ratio).max()) for e in
                    (prob.evaluate(t) for t in _near_grid(prob, theta, np.array(
                        [0.02, 0.02, np.radians(1.0)])))
                    if feasibility(e) >= -FEAS_TOL), default=np.inf)
        assert best >= o.cost_opt - 1e-4, f"step {o.step}: grid point {best} < {o.cost_opt}"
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


def test_sway_lp_optimum_is_its_lp_and_locally_best(athlete: Robot, ref: GaitPlan) -> None:
    prob = step_problems(athlete, ref, 3, ("x", "y", "yaw"), "lift", 0.05)[0]
    zi = optimise_step(prob, 3, "lift")  # seeded as predict seeds it
    o = optimise_step_lp(prob, 3, "lift", variant="full", x0=zi.offset[list(prob.dof_idx)])
    theta = o.offset[list(prob.dof_idx)]
    assert feasibility(prob.evaluate(theta)) >= -FEAS_TOL
    # the cost is the LP of the optimal pose rebuilt from the foundation's kinematics and
    # solved anew by linprog (not the persistent HiGHS model the optimiser used)
    pose = offset_pose(next(m for m in ref.moves if m.step == 3).start.base_pose, o.offset)
    lift = next(m for m in ref.moves if m.step == 3 and m.kind == "lift")
    q = solve_ik(athlete, pose, lift.goal.contacts_world_m[None], lift.goal.q_rad)
    kin = leg_kinematics(athlete, pose, q)
    ld = lift.goal.lift_m <= 0
    tau_max = athlete.tau_max_nm.reshape(6, 6)[ld]
    model = build_lp(kin.gravity_torque_nm[0][ld], kin.jacobian[0][ld], tau_max,
                     kin.contact_world_m[0][ld], kin.com_world_m[0], athlete.weight_n, 1.0,
                     "full")
    sol = solve_lp(model, kin.gravity_torque_nm[0][ld], kin.jacobian[0][ld], tau_max)
    assert sol.t == pytest.approx(o.cost_opt, abs=1e-6)
    assert o.cost_opt < o.cost_ref - 0.005  # the body offset helps the LP too
    grid = [t for t in _near_grid(prob, theta, np.array([0.02, 0.02, np.radians(1.0)]), 3)
            if feasibility(prob.evaluate(t)) >= -FEAS_TOL]
    costs = [lp_at(prob, prob.evaluate(t), "full", 1.0).t for t in grid]
    # the LP optimum is only piecewise smooth in the offset: SLSQP on it stalled within ~1e-3
    # of the best grid point (2.5e-3 without the seed); the sequential LP, exact on the kinks,
    # leaves no grid point better
    assert min(costs) >= o.cost_opt - 1e-6


@pytest.mark.parametrize(("dofs", "match"), [((), "empty"), (("x", "q"), "unknown"),
                                             (("x", "x"), "repeats")])
def test_bad_dof_subsets(athlete: Robot, ref: GaitPlan, dofs: tuple, match: str) -> None:
    with pytest.raises(OptimisationError, match=match):
        optimise_sway(athlete, ref, dofs=dofs, steps=[1])
