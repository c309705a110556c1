"""The batched costing and its scheduling against the per-move costing they replaced.

* :func:`pipeline.gait.margins.support_margins` against the per-pose SSM, conservative SSM
  and NESM of :mod:`pipeline.gait.stability` (hexagon, five, four and three feet, collinear
  sides, a CoM outside): the same numbers (to 1e-12 relative, :data:`RTOL`), and the hand
  value of a square.
* :func:`pipeline.gait.evaluate.cost_moves` batched against ``batched=False`` (one move at a
  time) on a flat walk, on a 10 deg slope and with infeasible moves (no spring solution;
  a CoM 2 m outside the support, which no LP can balance): every field of every move equal.
* The prediction through the pool (:mod:`pipeline.gait.finishjobs`: chunks of a few moves,
  warm-started LPs, a chunk of one move) against each approach's plan costed whole, one move
  at a time: every approach on a 4-step walk with springs, the plain ones on a 10 deg slope;
  an LP approach's moves to their optimum (a degenerate LP's vertex depends on the warm start).
* :func:`pipeline.gait.loggedlifts.logged_lift_costs` batched against step by step.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from pipeline.gait import finishjobs
from pipeline.gait.evaluate import FORCE_MODELS, MoveCost, cost_moves, evaluate_plan, plan_geometry
from pipeline.gait.footfalls import predict_walk, walk_footfalls_from_plan
from pipeline.gait.loggedlifts import logged_lift_costs
from pipeline.gait.margins import support_margins
from pipeline.gait.predict import Scenario, costed, predict_plan
from pipeline.gait.reference import plan_reference_gait
from pipeline.gait.skeleton import GaitPlan
from pipeline.gait.slope import Slope, place_on_slope
from pipeline.gait.stability import conservative_stability_margin, nesm, static_stability_margin
from pipeline.robot.model import Robot, default_robot
from pipeline.simulate.plans import first_steps
from pipeline.statics.springs import Springs

RTOL = 1e-12
"""The batched and per-move paths do the same arithmetic in other array layouts and batch
sizes: equal on this machine, but a BLAS or SIMD build may round a batched product in
another order, so floats are compared to 1e-12 of their scale, not bit for bit."""


def _same(a: Any, b: Any) -> bool:
    if a is None or b is None:
        return a is b
    if dataclasses.is_dataclass(a):
        return all(_same(getattr(a, f.name), getattr(b, f.name))
                   for f in dataclasses.fields(a))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (np.ndarray, float)):
        x, y = np.asarray(a), np.asarray(b)
        if x.shape != y.shape:
            return False
        if x.dtype.kind != "f":
            return bool(np.array_equal(x, y))
        scale = max(1.0, float(np.nanmax(np.abs(np.where(np.isfinite(y), y, 0.0)), initial=0)))
        return bool(np.allclose(x, y, rtol=RTOL, atol=RTOL * scale, equal_nan=True)
                    and np.array_equal(np.isinf(x), np.isinf(y)))
    return bool(a == b)


VERTEX_FIELDS = ("forces_world_n", "tau_ratio", "critical_joint", "mu_needed", "tolerances")
"""What an LP's optimal vertex decides: a degenerate LP (several force sets reach the same
optimum t, e.g. several joints at t) has several, and a warm start from another basis (a
chunk's moves solved after other moves than in the whole plan) may end at another one."""


def _assert_same_moves(got: tuple[MoveCost, ...], want: tuple[MoveCost, ...], what: str,
                       lp: bool = False) -> None:
    """Every field equal; for an LP's costs (``lp``) the optimum t (``max_ratio``) to 1e-9,
    the vertex's forces an optimum of the same LP (their max ratio is t, the balance holds)
    and every field the vertex does not decide equal."""
    assert len(got) == len(want), what
    for x, y in zip(got, want, strict=True):
        skip = ("extra", "max_ratio", *VERTEX_FIELDS) if lp else ("extra",)
        bad = [f.name for f in dataclasses.fields(x)
               if f.name not in skip and not _same(getattr(x, f.name), getattr(y, f.name))]
        assert not bad, f"{what}: move {x.index} ({x.label}) differs in {bad}"
        if lp and not x.infeasible:
            assert abs(x.max_ratio - y.max_ratio) <= 1e-9, (what, x.index)
            loaded = np.repeat(x.loaded, len(x.tau_ratio) // len(x.loaded))
            assert np.max(x.tau_ratio[loaded]) == pytest.approx(x.max_ratio, abs=1e-12)
            np.testing.assert_allclose(x.forces_world_n.sum(axis=0),
                                       y.forces_world_n.sum(axis=0), atol=1e-6)


@pytest.fixture(scope="module")
def heavy() -> Robot:
    return default_robot(192.0)


@pytest.fixture(scope="module")
def flat(heavy: Robot) -> GaitPlan:
    return plan_reference_gait(heavy, distance_m=1.5)


@pytest.fixture(scope="module")
def slope10(heavy: Robot, flat: GaitPlan) -> GaitPlan:
    return place_on_slope(heavy, flat, Slope.from_degrees(10.0)).plan


def test_margins_match_the_per_pose_functions() -> None:
    rng = np.random.default_rng(3)
    ang = np.radians(np.arange(6) * 60.0)
    hexagon = np.stack([1.5 * np.cos(ang), 1.5 * np.sin(ang), np.zeros(6)], axis=1)
    stances, masks, coms = [], [], []
    for _ in range(300):
        p = hexagon + rng.normal(scale=0.15, size=(6, 3)) * [1, 1, 0.2]
        ld = rng.random(6) < 0.8
        stances.append(p)
        masks.append(ld)
        coms.append(np.r_[rng.normal(scale=0.6, size=2), 1.0])
    # straight sides: legs 1-3 on x = 1 (the middle one inside the side), a CoM outside
    line = hexagon.copy()
    line[:3, 0], line[:3, 1] = 1.0, [-1.0, 0.0, 1.0]
    for ld, com in (([1, 1, 1, 1, 1, 1], [0.0, 0.0, 1.0]), ([1, 1, 1, 0, 1, 0], [0.3, 0, 1]),
                    ([1, 1, 1, 0, 0, 0], [0.0, 0.0, 1.0]), ([1, 1, 1, 1, 1, 1], [3.0, 0, 1])):
        stances.append(line)
        masks.append(np.array(ld, bool))
        coms.append(np.array(com, float))
    p, ld_all, c = np.array(stances), np.array(masks), np.array(coms)
    got = support_margins(p, ld_all, c)
    for i in range(len(p)):
        assert _same(got.ssm_m[i], static_stability_margin(p[i], ld_all[i], c[i])), i
        assert _same(got.ssm_conservative_m[i],
                     conservative_stability_margin(p[i], ld_all[i], c[i])), i
        assert _same(got.nesm_m[i], nesm(p[i], ld_all[i], c[i])), i
    assert got.ssm_m[-2] == -np.inf and np.isnan(got.ssm_conservative_m[-2])  # collinear
    assert got.ssm_m[-1] == pytest.approx(-2.0)  # the CoM 2 m outside the side x = 1
    # a 2 m square, CoM 0.5 m over its centre: SSM 1 m, NESM sqrt(1.25) - 0.5 (eq. 3.3)
    sq = np.array([[[1, 1, 0], [-1, 1, 0], [-1, -1, 0], [1, -1, 0]]], float)
    m = support_margins(sq, np.ones((1, 4), bool), np.array([[0, 0, 0.5]]))
    assert m.ssm_m[0] == pytest.approx(1.0) and m.ssm_conservative_m[0] == pytest.approx(0.0)
    assert m.nesm_m[0] == pytest.approx(np.sqrt(1.25) - 0.5)


@pytest.mark.parametrize("where", ["flat", "slope10", "infeasible"])
def test_batched_costs_are_the_per_move_costs(heavy: Robot, flat: GaitPlan,
                                              slope10: GaitPlan, where: str) -> None:
    plan = slope10 if where == "slope10" else flat
    springs = Springs.uniform(heavy.n_legs)
    n_bad = 0
    for model in FORCE_MODELS:
        sp = None if model == "zero_interaction" else springs
        st = plan_geometry(heavy, plan, sp)
        if where == "infeasible":  # no spring solution at 3 and 8; the CoM far out at 12, 13
            ok = st.ok.copy()
            ok[[3, 8]] = False
            com = st.com_world_m.copy()
            com[[12, 13], 0] += 2.0
            st = dataclasses.replace(st, ok=ok, com_world_m=com)
        kw: dict[str, Any] = {"mu_s": 0.5, "springs": sp, "with_tolerances": True}
        got = cost_moves(heavy, plan, st, model, batched=True, **kw)
        want = cost_moves(heavy, plan, st, model, batched=False, **kw)
        _assert_same_moves(got.moves, want.moves, f"{where} {model}")
        assert len(got.lp_times_s) == len(want.lp_times_s)
        n_bad += sum(m.infeasible for m in got.moves)
        assert all(m.tolerances is not None for m in got.moves if not m.infeasible)
    if where == "infeasible":  # 2 moves a model without forces, 2 more the LPs cannot balance
        assert n_bad == 4 * 2 + 2 * 2
        assert all(m.ssm_m < -1.0 for m in got.moves[12:14])


@pytest.fixture()
def small_chunks(monkeypatch: pytest.MonkeyPatch) -> None:
    """Chunks of 8 moves (a 4-step walk has 17; the last chunk holds one): warm-ups and
    joins every other step."""
    monkeypatch.setattr(finishjobs, "CHUNK_MOVES", 8)


def _whole(robot: Robot, plan: GaitPlan, sc: Scenario, name: str) -> tuple[MoveCost, ...]:
    c = costed(robot, sc, name)
    return evaluate_plan(robot, plan, c.model, mu_s=sc.mu_s, springs=c.springs,
                         with_tolerances=sc.with_tolerances, batched=False).moves


def test_pooled_prediction_is_the_whole_plan_costing(athlete: Robot, small_chunks: None
                                                     ) -> None:
    walk = walk_footfalls_from_plan(first_steps(plan_reference_gait(athlete), 4))
    springs = Springs.uniform(athlete.n_legs)
    wp = predict_walk(athlete, walk, springs=springs, workers=2)
    pred = wp.prediction
    assert len(pred.approaches) == 6
    heavy = athlete.with_payload(0.0)
    for name, a in pred.approaches.items():
        assert len(a.cost.moves) >= 2 * 8
        assert [m.index for m in a.cost.moves] == list(range(len(a.plan.moves)))
        _assert_same_moves(a.cost.moves, _whole(heavy, a.plan, pred.scenario, name), name,
                           lp=name.endswith("lp"))
    # the walk's rows are those of the moves, in order
    ref = wp.approaches["reference"]
    assert [m["max_tau_ratio"] for m in ref.moves] == [
        m.max_ratio for m in pred.approaches["reference"].cost.moves]


def test_pooled_prediction_on_a_slope(heavy: Robot, slope10: GaitPlan, small_chunks: None
                                      ) -> None:
    sc = Scenario(springs=Springs.uniform(heavy.n_legs), workers=2, payload_kg=192.0,
                  approaches=("reference", "tangential_lp", "full_lp"),
                  slope=Slope.from_degrees(10.0))
    pred = predict_plan(heavy, slope10, sc)
    for name, a in pred.approaches.items():
        _assert_same_moves(a.cost.moves, _whole(heavy, slope10, pred.scenario, name), name,
                           lp=name.endswith("lp"))
    inline = predict_plan(heavy, slope10, dataclasses.replace(sc, workers=1))
    for name, a in inline.approaches.items():
        _assert_same_moves(a.cost.moves, pred.approaches[name].cost.moves, f"inline {name}",
                           lp=name.endswith("lp"))


def test_logged_lifts_batched_as_step_by_step(athlete: Robot, flat: GaitPlan) -> None:
    heavy = athlete.with_payload(0.0)
    plan = plan_reference_gait(heavy, distance_m=1.5)
    walk = walk_footfalls_from_plan(plan)
    lifts = [m for m in plan.moves if m.kind == "lift"]
    # commanded poses from the plan, one 2 m off (its legs cannot reach: that row's error)
    steps = []
    for k, (st, lift) in enumerate(zip(walk.steps, lifts, strict=True)):
        pose = np.array(lift.goal.base_pose)
        if k == 2:
            pose[2] += 2.0
        steps.append(dataclasses.replace(st, base_pose_commanded=pose))
    walk = dataclasses.replace(walk, steps=tuple(steps))
    for springs in (None, Springs.uniform(heavy.n_legs)):
        got = logged_lift_costs(heavy, plan, walk, springs)
        want = logged_lift_costs(heavy, plan, walk, springs, batched=False)
        assert got is not None and want is not None and len(got) == len(walk.steps)
        assert got[2]["infeasible"] and got[2]["reason"] == want[2]["reason"] != ""
        for r, s in zip(got, want, strict=True):
            assert r.keys() == s.keys() and r["critical_joint"] == s["critical_joint"]
            np.testing.assert_allclose(r["max_tau_ratio"], s["max_tau_ratio"], rtol=1e-12)
        # the joint-torque peak at the planned pose: the reference plan's own cost there
        ok = [r for r in got if not r["infeasible"]]
        assert len(ok) == len(got) - 1
