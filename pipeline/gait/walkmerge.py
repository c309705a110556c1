"""One prediction of a walk from the predictions of its segments (runs of predictable steps).

In: the :class:`~pipeline.gait.predict.Prediction` of each
:class:`~pipeline.gait.walkschedule.WalkSegment` (steps numbered from 1 within each). Out: one
:class:`~pipeline.gait.predict.Prediction` with the walk's step numbers and moves indexed in
order; the steps no segment holds (not predicted) have no moves. The plans of a walk with such
a gap are a record, not one executable path: a gap lies between two segments' moves.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from pipeline.gait.evaluate import MoveCost, PlanCost
from pipeline.gait.predict import ApproachResult, Prediction, approach_warnings
from pipeline.gait.skeleton import GaitPlan, Move


def _plan(plans: Sequence[GaitPlan], offsets: Sequence[int]) -> GaitPlan:
    moves: list[Move] = []
    for plan, off in zip(plans, offsets, strict=True):
        for m in plan.moves:
            moves.append(dataclasses.replace(m, index=len(moves), step=m.step + off))
    return dataclasses.replace(plans[0], moves=tuple(moves))


def _approach(parts: Sequence[ApproachResult], offsets: Sequence[int]) -> ApproachResult:
    cost_moves: list[MoveCost] = []
    for a, off in zip(parts, offsets, strict=True):
        for c in a.cost.moves:
            cost_moves.append(dataclasses.replace(c, index=len(cost_moves), step=c.step + off))
    optima = tuple(dataclasses.replace(o, step=o.step + off)
                   for a, off in zip(parts, offsets, strict=True) for o in a.optima)
    return ApproachResult(
        name=parts[0].name, plan=_plan([a.plan for a in parts], offsets),
        cost=PlanCost(moves=tuple(cost_moves),
                      lp_times_s=tuple(t for a in parts for t in a.cost.lp_times_s)),
        optima=optima, wall_s=sum(a.wall_s for a in parts),
        step_times_s=tuple(t for a in parts for t in a.step_times_s))


def merge_predictions(preds: Sequence[Prediction], first_steps: Sequence[int]) -> Prediction:
    """The walk's prediction (module docstring); ``first_steps[i]`` the walk's step number of
    segment i's step 1."""
    if len(preds) == 1 and first_steps[0] == 1:
        return preds[0]
    offsets = [k - 1 for k in first_steps]
    approaches = {name: _approach([p.approaches[name] for p in preds], offsets)
                  for name in preds[0].approaches}
    timings: dict[str, float] = {}
    for p in preds:
        for k, v in p.timings.items():
            timings[k] = timings.get(k, 0.0) + v
    return Prediction(scenario=preds[0].scenario, robot_name=preds[0].robot_name,
                      reference=_plan([p.reference for p in preds], offsets),
                      approaches=approaches, timings=timings,
                      warnings=approach_warnings(approaches),
                      robot_is_default=preds[0].robot_is_default)
