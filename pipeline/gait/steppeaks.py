"""Per-step peaks of a predicted gait as the estimate counts them, and the sway gait kept no worse
than the reference on every step (thesis §4.4: the reference pose is the SQP's initial guess,
so the optimum can only improve on it).

In: a gait's moves as rows ``{index, kind, leg, step, max_tau_ratio, critical_joint,
infeasible}`` (:class:`~pipeline.gait.footfalls.WalkApproach` ``moves``); for
:func:`sway_no_worse` the robot, the reference plan, the costed reference and sway
:class:`~pipeline.gait.predict.ApproachResult` and the :class:`~pipeline.gait.predict.Scenario`.
Out: ``{step: {peak, critical_joint}}`` (:func:`step_peaks_from_moves`) and the sway result
with each step that costs more than the reference's put back at the reference pose.

Counting (the estimate's): a step is the body shift just before its lift, then its lift,
swing and plant; the planner costs a move at its end pose and the robot passes its start pose
too (the previous move's end), so a move's peak is the larger of the two
(:func:`interval_peaks`). A move whose step is more than one after the previous move's starts
afresh: the steps between were not predicted (:mod:`pipeline.gait.walkschedule`).

Why the check: the SQP minimises the rigid, zero-interaction cost (§4.3) at the commanded
pose and keeps its optimum only if no worse there (:func:`pipeline.gait.sway.finish_step`);
the gaits are then costed with the spring-mass forces after sag, and the straight body shift
into an optimum is a move of its own. Either can make a sway step cost more than the
reference's. Such steps keep the reference pose (status ``"reference"``, all at once); one
that already does has the step before it do so too (the shift into the step starts at that
step's pose); the plan is repaired and re-costed until no step is worse. With every step at
its reference pose the two gaits cost the same, so the loop ends.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from pipeline.fileio.jsonsafe import finite_or_none
from pipeline.gait.evaluate import PlanCost, evaluate_plan
from pipeline.gait.predict import FORCE_MODEL, ApproachResult, Scenario
from pipeline.gait.skeleton import GaitPlan
from pipeline.gait.sway import repair_sway_plan
from pipeline.robot.model import Robot

NO_WORSE_TOL = 1e-9
"""A sway step costs more than the reference's beyond this (fraction of tau_max)."""


def move_cost(m: Mapping[str, Any]) -> float | None:
    """The planner's cost of a move (at its end pose), None if infeasible or missing."""
    if m.get("infeasible"):
        return None
    for key in ("max_tau_ratio", "peak_tau_ratio", "peak"):
        if key in m:
            return finite_or_none(m[key])
    return None


def interval_peaks(moves: Sequence[Mapping[str, Any]]) -> list[tuple[float | None, Any]]:
    """Per move, ``(peak, critical joint)`` over the whole move (module docstring). The first
    move of the walk, and the first after a gap of steps, has no costed start."""
    out: list[tuple[float | None, Any]] = []
    prev: tuple[float | None, Any] = (None, None)
    prev_step: int | None = None
    for m in moves:
        step = m.get("step")
        if prev_step is not None and step is not None and int(step) > prev_step + 1:
            prev = (None, None)
        own = (move_cost(m), m.get("critical_joint"))
        cands = [(v, j) for v, j in (prev, own) if v is not None]
        out.append(max(cands, key=lambda c: c[0]) if cands else (None, None))
        prev = own
        prev_step = None if step is None else int(step)
    return out


def step_peaks_from_moves(moves: Sequence[Mapping[str, Any]]) -> dict[int, dict[str, Any]]:
    """Per step, the peak and critical joint over its moves *as the estimate counts them*
    (module docstring). (The planner's own per-step lists end each step with the shift after
    it, so its last step would carry the walk's final shift, which the log does not hold.)"""
    peaks = interval_peaks(moves)
    out: dict[int, dict[str, Any]] = {}
    for i, m in enumerate(moves):
        if m.get("kind") not in ("lift", "swing", "plant") or m.get("step") is None:
            continue
        group = [i]
        if m["kind"] == "lift" and i > 0 and moves[i - 1].get("kind") == "shift":
            group.append(i - 1)
        for g in group:
            v, joint = peaks[g]
            if v is None:
                continue
            best = out.get(int(m["step"]))
            if best is None or v > best["peak"]:
                out[int(m["step"])] = {"peak": v, "critical_joint": joint}
    return out


def cost_rows(cost: PlanCost) -> list[dict[str, Any]]:
    """The move rows (module docstring) of a :class:`~pipeline.gait.evaluate.PlanCost`."""
    return [{"index": m.index, "kind": m.kind, "leg": m.leg, "step": m.step,
             "max_tau_ratio": m.max_ratio, "critical_joint": m.critical_joint,
             "infeasible": m.infeasible} for m in cost.moves]


def worse_steps(ref_cost: PlanCost, sway_cost: PlanCost) -> list[int]:
    """Steps whose sway peak exceeds the reference's (or is missing where the reference has
    one), in order."""
    ref = step_peaks_from_moves(cost_rows(ref_cost))
    sway = step_peaks_from_moves(cost_rows(sway_cost))
    return sorted(s for s, r in ref.items()
                  if s not in sway or sway[s]["peak"] > r["peak"] + NO_WORSE_TOL)


def sway_no_worse(robot: Robot, ref_plan: GaitPlan, ref_cost: PlanCost, sway: ApproachResult,
                  scenario: Scenario, max_rounds: int | None = None) -> ApproachResult:
    """``sway`` (an :class:`~pipeline.gait.predict.ApproachResult` over ``ref_plan``) with
    every step that costs more than in the reference gait's ``ref_cost`` put back at its
    reference pose (module docstring). ``scenario`` gives the DOFs, granularity, SSM margin, force
    model, mu_s and springs the sway result was made and costed with."""
    scenario = scenario.for_robot(robot)
    kept: set[int] = set()
    result = sway
    model = FORCE_MODEL[sway.name]
    if model == "zero_interaction":
        model = scenario.cost_force_model
    rounds = max_rounds if max_rounds is not None else 2 * ref_plan.n_steps + 2
    for _ in range(rounds):
        worse = worse_steps(ref_cost, result.cost)
        if not worse:
            return result
        more: set[int] = set()
        for step in worse:  # every worse step at once (a long walk needs few rounds)
            while step in kept and step > 1:
                step -= 1
            if step not in kept:
                more.add(step)
        if not more:
            return result  # every step before is at its reference pose already
        kept |= more
        optima = [o if o.step not in kept or np.allclose(o.offset, 0.0) else
                  dataclasses.replace(o, offset=np.zeros(6), cost_opt=o.cost_ref,
                                      status="reference",
                                      reason="kept the reference pose: the optimum cost more "
                                      "than the reference gait with the forces it is costed "
                                      "with") for o in result.optima]
        plan, opt = repair_sway_plan(robot, ref_plan, optima, scenario.granularity,
                                     scenario.dofs, scenario.ssm_m, kind=sway.name)
        cost = evaluate_plan(robot, plan, model, mu_s=scenario.mu_s, springs=scenario.springs,
                             with_tolerances=scenario.with_tolerances)
        result = ApproachResult(name=sway.name, plan=plan, cost=cost, optima=tuple(opt),
                                wall_s=sway.wall_s, step_times_s=sway.step_times_s)
    return result
