"""The crawl of the shipped quadruped and of ANYmal C (example-robot-data, skipped without it)
(thesis §3.3.1, §3.5): the lateral sequence one leg at a time, the body shifted into the next
support triangle before each lift with the stated margin (checked with scipy's Qhull, not the
code's SSM), equilibrium of every planned pose, joint limits, and the before-lift rule recovered
from the plan's footfalls."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from pipeline.gait import GaitPlan, plan_reference_gait
from pipeline.gait.errors import GaitPlanningError
from pipeline.gait.gaitdefaults import gait_defaults
from pipeline.gait.skeleton import sample_move
from pipeline.gait.walkfootfalls import walk_footfalls_from_plan
from pipeline.gait.walkref import reference_plan_for_walk, rule_body_poses
from pipeline.robot.ik import solve_ik
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot, load_robot_file
from pipeline.robot.poses import driving_pose
from pipeline.robot.quadruped import quadruped_robot_file
from pipeline.statics.pose import pose_statics
from tests.robot._foreign import load_public

FRACTIONS = np.linspace(0.0, 1.0, 9)  # finer than the planner's own checks


@pytest.fixture(scope="module", params=["shipped", "anymal_c"])
def quad(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Robot:
    if request.param == "anymal_c":
        return load_public("anymal_c", tmp_path_factory.mktemp("anymal"))
    return load_robot_file(quadruped_robot_file())


@pytest.fixture(scope="module")
def crawl(quad: Robot) -> GaitPlan:
    return plan_reference_gait(quad)


def _margin(points_xy: np.ndarray, p_xy: np.ndarray) -> float:
    """Distance (m) of p to the edges of the hull of ``points_xy``, positive inside (Qhull)."""
    eq = ConvexHull(points_xy).equations  # n . x + c <= 0 inside, n unit outward
    return float(-(eq[:, :2] @ p_xy + eq[:, 2]).max())


def test_lateral_sequence_one_leg_at_a_time(quad: Robot, crawl: GaitPlan) -> None:
    names = [quad.leg_names[m.leg - 1] for m in crawl.moves if m.kind == "lift"]
    assert names[:8] == ["RH", "RF", "LH", "LF"] * 2
    # per step: shift into the support triangle, then lift, swing, plant
    assert [m.kind for m in crawl.moves[:4]] == ["shift", "lift", "swing", "plant"]
    lifted = np.array([m.goal.lift_m > 0 for m in crawl.moves])
    assert lifted.sum(axis=1).max() == 1  # never two feet in the air
    # duty factor: a foot is in the air for its lift, swing and plant, 3 of a cycle's 16 moves
    in_air = np.array([[m.leg == leg and m.kind != "shift" for m in crawl.moves]
                       for leg in range(1, 5)])
    per_cycle = in_air.sum(axis=1) / (len(crawl.moves) / 16)
    assert np.all(1.0 - per_cycle / 16 >= 0.75)


def test_com_inside_the_triangle_with_the_stated_margin(quad: Robot, crawl: GaitPlan) -> None:
    margin = gait_defaults(quad).min_ssm_m
    assert 0.03 <= margin <= 0.06  # r/10 of a 0.42 m (ANYmal 0.55 m) footprint
    worst_air, worst_down = np.inf, np.inf
    for m in crawl.moves:
        base, contacts, lift = sample_move(m, FRACTIONS)
        q = solve_ik(quad, base, contacts, m.start.q_rad)
        com = leg_kinematics(quad, base, q, jacobians=False, gravity=False).com_world_m
        for c, h, g in zip(contacts, lift, com, strict=True):
            d = _margin(c[h <= 0, :2], g[:2])
            if (h > 0).any():
                worst_air = min(worst_air, d)
            else:
                worst_down = min(worst_down, d)
    assert worst_air >= margin - 1e-5  # between the checked samples too
    assert worst_air <= margin + 1e-3  # and no more than needed: the nearest stable body
    assert worst_down >= margin - 1e-5


def test_every_planned_pose_is_in_equilibrium(quad: Robot, crawl: GaitPlan) -> None:
    wps = crawl.waypoints()
    base = np.array([w.base_pose for w in wps])
    q = np.array([w.q_rad for w in wps])
    loaded = np.array([w.lift_m <= 0 for w in wps])
    st = pose_statics(quad, base, q, loaded=loaded)
    f = st.forces_world_n
    assert np.allclose(f.sum(axis=1), [0.0, 0.0, quad.weight_n], atol=1e-6 * quad.weight_n)
    arm = st.contact_world_m - st.com_world_m[:, None]
    assert np.abs(np.cross(arm, f).sum(axis=1)).max() < 1e-6 * quad.weight_n
    assert np.all(f[~loaded] == 0.0)
    assert f[..., 2][loaded].min() > 0.0  # statically stable: every loaded foot pushes
    # the IK met every footfall within the joint limits
    kin = leg_kinematics(quad, base, q, jacobians=False, gravity=False)
    want = np.array([w.contacts_world_m for w in wps])
    assert np.abs(kin.contact_world_m - want).max() < 1e-6
    assert np.all(q >= quad.q_min_rad - 1e-9) and np.all(q <= quad.q_max_rad + 1e-9)


def test_walk_advances_and_starts_from_the_stand(quad: Robot, crawl: GaitPlan) -> None:
    dflt = gait_defaults(quad)
    start = crawl.moves[0].start
    base0, q0 = driving_pose(quad)
    assert np.array_equal(start.base_pose, base0) and np.array_equal(start.q_rad, q0)
    assert start.contacts_world_m[:, 2] == pytest.approx(np.zeros(4), abs=1e-12)
    end = crawl.moves[-1].goal.base_pose
    assert np.allclose(end[:3] - base0[:3], [dflt.distance_m, 0.0, 0.0], atol=1e-12)
    swings = [m for m in crawl.moves if m.kind == "swing"]
    for m in swings[8:-4]:  # steady state: every foot moves one stride
        d = m.goal.contacts_world_m[m.leg - 1] - m.start.contacts_world_m[m.leg - 1]
        assert d[0] == pytest.approx(dflt.step_length_m)


def test_rule_over_the_footfalls_gives_the_same_body_poses(quad: Robot, crawl: GaitPlan
                                                           ) -> None:
    walk = walk_footfalls_from_plan(crawl)
    walk = type(walk)(initial_base_pose=walk.initial_base_pose,
                      initial_contacts_world_m=walk.initial_contacts_world_m,
                      steps=tuple(type(s)(leg=s.leg, contact_world_m=s.contact_world_m)
                                  for s in walk.steps))  # footfalls only, no logged poses
    bases, sched = rule_body_poses(quad, walk)
    lifts = np.array([m.start.base_pose for m in crawl.moves if m.kind == "lift"])
    assert sched.residual_m < 1e-9
    assert np.abs(bases[:-1] - lifts).max() < 1e-9
    assert np.abs(bases[-1] - crawl.moves[-1].goal.base_pose).max() < 1e-9
    plan, _ = reference_plan_for_walk(quad, walk)
    got = np.array([w.base_pose for w in plan.waypoints()])
    want = np.array([w.base_pose for w in crawl.waypoints()])
    assert got.shape == want.shape and np.abs(got - want).max() < 1e-9


def test_unreachable_crawl_names_the_step_and_leg() -> None:
    quad = load_robot_file(quadruped_robot_file())
    with pytest.raises(GaitPlanningError, match=r"step \d+ \(leg \d\)"):
        plan_reference_gait(quad, distance_m=1.0, step_length_m=2.0)
    with pytest.raises(GaitPlanningError, match=r"step 1 \(leg 4\).*margin"):
        plan_reference_gait(quad, distance_m=0.5, min_ssm_m=0.3)
