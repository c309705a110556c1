"""Prediction over logged footfalls: the six approaches of thesis Fig. 6.18 on a given walk.

The public API of prediction over logged footfalls: :class:`StepFootfall`,
:class:`WalkFootfalls` (:mod:`pipeline.gait.walkfootfalls`), :func:`walk_footfalls_from_plan`,
:func:`predict_walk`, :class:`WalkPrediction`, :class:`WalkApproach`.

In: a robot (without payload), a :class:`WalkFootfalls` (any walk: the
footfalls of a log, swaylab's or not), the approaches, springs (a calibrated springs file's
:class:`~pipeline.statics.springs.Springs`, or None), mu_s and the payload. Out: a
:class:`WalkPrediction`, JSON-safe through ``to_dict()``.

The reference gait keeps the logged footfalls and moves the body by the reference planner's
rule at the logged standing height (:func:`~pipeline.gait.walkref.rule_body_poses`) on every
step the rule can walk; where it cannot (a leg out of reach, the centre of mass outside the
support), at the commanded body pose the log shows for that step
(:mod:`pipeline.gait.walkschedule`: per step the schedule ``rule`` / ``logged`` and why). A
step neither makes walkable is left out alone (``unreachable``, with its reason); the others
are predicted in runs (:mod:`pipeline.gait.walkmerge`). The sway approaches optimise the body
pose of each step over the same footfalls from the reference's pose (SQP, ch. 4 and
§6.4.3-6.4.4); every approach is then costed by :func:`pipeline.gait.predict.predict_plan` (with
springs: the spring-mass forces at the pose after sag, :mod:`pipeline.gait.evaluate`), and the
sway gait is kept no worse than the reference on every step
(:func:`pipeline.gait.steppeaks.sway_no_worse`).
Per approach: the peak torque ratio (fraction, 1.0 = saturation), per step and per move the max
ratio and its critical joint, the friction the forces need (eq. 6.7), infeasible-move flags;
for the reference and sway gaits the chapter-5 tolerances at each step's lift waypoint (the
pose where the stepping leg is off the ground) and their minima; optionally (slow) the payload
capacity (:func:`~pipeline.gait.payload.capacity_search`). When every step carries a body
pose from the log, also each step's cost at that pose (:func:`logged_lift_costs`), to set
beside the measured torques. Body poses are named as in :mod:`pipeline.gait.walkfootfalls`
(logged = as measured, commanded = before sag, sagged = the model's pose after sag).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.fileio.jsonsafe import json_safe
from pipeline.gait.errors import NoPredictableStepError
from pipeline.gait.evaluate import MoveCost, evaluate_plan
from pipeline.gait.gaitdefaults import gait_defaults
from pipeline.gait.loggedlifts import logged_lift_costs
from pipeline.gait.payload import Capacity, capacity_search
from pipeline.gait.predict import (
    APPROACHES,
    ApproachResult,
    Prediction,
    Scenario,
    approach_warnings,
    predict_plan,
)
from pipeline.gait.skeleton import GaitPlan
from pipeline.gait.steppeaks import sway_no_worse
from pipeline.gait.sway import DEFAULT_DOFS
from pipeline.gait.walkfootfalls import StepFootfall, WalkFootfalls, walk_footfalls_from_plan
from pipeline.gait.walkmerge import merge_predictions
from pipeline.gait.walkref import BodySchedule, rule_body_poses
from pipeline.gait.walkschedule import StepSchedule, WalkSegment, choose_schedules, segment_plans
from pipeline.robot.model import Robot
from pipeline.robot.poses import driving_pose
from pipeline.statics.springs import Springs

__all__ = ["StepFootfall", "WalkApproach", "WalkFootfalls", "WalkPrediction", "predict_walk",
           "walk_footfalls_from_plan"]

TOLERANCE_APPROACHES = ("reference", "sway")


@dataclass(frozen=True)
class WalkApproach:
    """One approach over the walk. peak: max over feasible moves of the max torque ratio
    (NaN if none is feasible); steps: per step {step, leg, peak_tau_ratio, critical_joint};
    moves: per move {index, kind, leg, step, max_tau_ratio, critical_joint, infeasible,
    reason}; friction_needed: largest |f_t|/f_z of a loaded foot; infeasible: per-move flags;
    tolerances: None or {per_step: [...], min_*, min_*_step, at_peak_step} (module docstring);
    capacity: payload capacity or None."""

    name: str
    peak: float
    steps: tuple[dict[str, Any], ...]
    moves: tuple[dict[str, Any], ...]
    friction_needed: float
    infeasible: tuple[bool, ...]
    tolerances: dict[str, Any] | None = None
    capacity: Capacity | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict (non-finite numbers as None)."""
        cap = None if self.capacity is None else {
            "payload_kg": self.capacity.payload_kg,
            "peak_at_capacity": self.capacity.peak_at_capacity,
            "converged": self.capacity.converged}
        return json_safe({"peak": self.peak, "steps": list(self.steps), "moves": list(self.moves),
                       "friction_needed": self.friction_needed,
                       "infeasible": list(self.infeasible), "n_infeasible": sum(self.infeasible),
                       "tolerances": self.tolerances, "capacity": cap})


@dataclass(frozen=True)
class WalkPrediction:
    """All approaches over one walk; ``schedule`` the reference rule's body schedule fitted
    to the footfalls; ``step_schedules`` per step which body schedule the reference gait used
    and why (:class:`~pipeline.gait.walkschedule.StepSchedule`); ``prediction`` the full
    :class:`~pipeline.gait.predict.Prediction` (plans, forces, poses; the steps not predicted
    have no moves); ``warnings`` approaches with infeasible moves; ``logged_lifts`` each
    step's cost at its pose from the log (:func:`logged_lift_costs`; None without)."""

    approaches: dict[str, WalkApproach]
    schedule: BodySchedule
    payload_kg: float
    springs_model: str
    prediction: Prediction = field(repr=False)
    warnings: tuple[str, ...] = ()
    logged_lifts: tuple[dict[str, Any], ...] | None = None
    step_schedules: tuple[StepSchedule, ...] = ()

    @property
    def n_predicted(self) -> int:
        """How many steps were predicted (not ``unreachable``)."""
        return sum(s.schedule != "unreachable" for s in self.step_schedules)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict of every approach plus the walk's schedule."""
        s = self.schedule
        return json_safe({
            "payload_kg": self.payload_kg, "springs": self.springs_model,
            "n_steps": self.prediction.reference.n_steps,
            "reference_schedule": {"direction": s.direction, "sigma_m": s.sigma_m,
                                   "end_step": s.end_step, "distance_m": s.distance_m,
                                   "body_displacement_m": s.displacement_m,
                                   "residual_m": s.residual_m},
            "warnings": list(self.warnings),
            "step_schedules": [st.to_dict() for st in self.step_schedules],
            "logged_lifts": None if self.logged_lifts is None else list(self.logged_lifts),
            "approaches": {n: a.to_dict() for n, a in self.approaches.items()}})


def step_tolerances(moves: tuple[MoveCost, ...]) -> dict[str, Any] | None:
    """Chapter-5 tolerances at each step's lift move and their minima over the walk: bump
    (mm), footfall offset (mm), contact slope (deg), tolerable f_z increase and tangential
    force (N), each with the leg that sets it. None if no tolerances were computed."""
    per_step = []
    for m in moves:
        if m.kind != "lift" or m.tolerances is None:
            continue
        t = m.tolerances
        legs = np.flatnonzero(m.loaded) + 1
        row: dict[str, Any] = {"step": m.step, "leg": m.leg}
        for key, vals in (("bump_mm", 1e3 * t.bump_m), ("offset_mm", 1e3 * t.offset_m),
                          ("slope_deg", np.degrees(t.slope_rad)), ("delta_fz_n", t.delta_fz_n),
                          ("delta_ft_n", t.delta_ft_n)):
            i = int(np.argmin(vals))
            row[key] = float(vals[i])
            row[f"{key}_leg"] = int(legs[i])
        per_step.append(row)
    if not per_step:
        return None
    out: dict[str, Any] = {"per_step": per_step}
    for key in ("bump_mm", "offset_mm", "slope_deg", "delta_fz_n", "delta_ft_n"):
        best = min(per_step, key=lambda r, k=key: float(r[k]))  # type: ignore[misc]
        out[f"min_{key}"] = best[key]
        out[f"min_{key}_step"] = best["step"]
    return out


def summarise(a: ApproachResult) -> WalkApproach:
    """The :class:`WalkApproach` of one costed approach (no tolerances or capacity)."""
    moves = tuple({"index": m.index, "kind": m.kind, "leg": m.leg, "step": m.step,
                   "max_tau_ratio": m.max_ratio, "critical_joint": m.critical_joint,
                   "infeasible": m.infeasible, "reason": m.reason} for m in a.cost.moves)
    by_step: dict[int, list[MoveCost]] = {}
    for m in a.cost.moves:  # one pass (a walk of hundreds of steps has thousands of moves)
        by_step.setdefault(m.step, []).append(m)
    steps = []
    for step in sorted(by_step):
        ok = [m for m in by_step[step] if not m.infeasible]
        leg = next(m.leg for m in by_step[step] if m.leg is not None)
        top = max(ok, key=lambda m: m.max_ratio) if ok else None
        steps.append({"step": step, "leg": leg,
                      "peak_tau_ratio": top.max_ratio if top else float("nan"),
                      "critical_joint": top.critical_joint if top else None})
    return WalkApproach(name=a.name, peak=a.peak, steps=tuple(steps), moves=moves,
                        friction_needed=a.mu_needed,
                        infeasible=tuple(m.infeasible for m in a.cost.moves))


def walk_segments(robot: Robot, footfalls: WalkFootfalls, springs: Springs | None,
                  lift_height_m: float, batched: bool = True
                  ) -> tuple[BodySchedule, tuple[StepSchedule, ...], list[WalkSegment]]:
    """The rule's fitted schedule, each step's body schedule and the reference plans of the
    runs of predictable steps (:mod:`pipeline.gait.walkschedule`). ``robot`` with payload.
    Raises FootfallsError for a malformed walk, NoPredictableStepError (one) for a walk with
    no predictable step."""
    hint = driving_pose(robot)[1]
    rule, sched = rule_body_poses(robot, footfalls, lift_height_m=lift_height_m, q_hint=hint)
    schedules = choose_schedules(robot, footfalls, rule, lift_height_m, hint, springs,
                                 batched)
    heading = float(np.arctan2(sched.direction[1], sched.direction[0]))
    segments = segment_plans(robot, footfalls, schedules, rule, lift_height_m, hint,
                             step_length_m=robot.n_legs * sched.sigma_m, heading_rad=heading)
    if not segments:
        raise NoPredictableStepError("no step of the walk can be predicted: " + "; ".join(
            f"step {s.step} (leg {s.leg}): {s.reason}" for s in schedules), schedules)
    return sched, schedules, segments


def predict_segment(robot: Robot, plan: GaitPlan, scenario: Scenario,
                    progress: Callable[[str, int, int], None] | None) -> Prediction:
    """Every approach over one segment's reference plan, the sway gait kept no worse than the
    reference on every step (:func:`~pipeline.gait.steppeaks.sway_no_worse`)."""
    pred = predict_plan(robot, plan, scenario, progress)
    sway = pred.approaches.get("sway")
    if sway is None:
        return pred
    ref = pred.approaches.get("reference")
    ref_cost = ref.cost if ref is not None else evaluate_plan(
        robot, plan, scenario.cost_force_model, mu_s=scenario.mu_s, springs=scenario.springs,
        with_tolerances=False)
    fixed = sway_no_worse(robot, plan, ref_cost, sway, scenario)
    approaches = {**pred.approaches, "sway": fixed}
    return dataclasses.replace(pred, approaches=approaches,
                               warnings=approach_warnings(approaches))


def predict_walk(robot: Robot, footfalls: WalkFootfalls, *,
                 approaches: tuple[str, ...] = APPROACHES, springs: Springs | None = None,
                 mu_s: float = 1.0, payload_kg: float = 0.0,
                 progress: Callable[[str, int, int], None] | None = None,
                 dofs: tuple[str, ...] = DEFAULT_DOFS,
                 lift_height_m: float | None = None, workers: int = 2,
                 with_tolerances: bool = True, with_capacity: bool = False,
                 fast: bool = True) -> WalkPrediction:
    """Every approach over the footfalls of a walk (module docstring).

    ``robot`` without payload; ``payload_kg`` at the chassis (the sample logs carry none).
    ``progress(stage, done, total)`` as :func:`~pipeline.gait.predict.predict`.
    ``with_capacity`` also finds each approach's payload capacity (re-optimising at several
    payloads: about 5-8 times the cost of the prediction). Raises
    :class:`~pipeline.gait.errors.FootfallsError` for a malformed walk,
    :class:`~pipeline.gait.errors.NoPredictableStepError` for one of which no step can be
    predicted (a step alone is only marked, ``step_schedules``), and
    :class:`~pipeline.gait.errors.OptimisationError` for bad options. ``fast`` False: the
    plain path the batched one replaced (:attr:`~pipeline.gait.predict.Scenario.fast`; the
    same results, tested, about twice the time).
    """
    heavy = robot.with_payload(payload_kg)
    dflt = gait_defaults(robot)
    lift = dflt.lift_height_m if lift_height_m is None else lift_height_m
    sched, schedules, segments = walk_segments(heavy, footfalls, springs, lift, fast)
    scenario = Scenario(payload_kg=payload_kg, mu_s=mu_s, springs=springs, dofs=tuple(dofs),
                        approaches=tuple(approaches), workers=workers,
                        with_tolerances=with_tolerances, fast=fast).for_robot(robot)
    pred = merge_predictions([predict_segment(heavy, seg.plan, scenario, progress)
                              for seg in segments], [seg.first_step for seg in segments])
    ref = pred.reference
    plans = [seg.plan for seg in segments]
    out: dict[str, WalkApproach] = {}
    for name, a in pred.approaches.items():
        summary = with_every_step(summarise(a), schedules)
        tol = step_tolerances(a.cost.moves) if name in TOLERANCE_APPROACHES else None
        pm = a.cost.peak_move
        if tol is not None and pm is not None:  # the thesis quotes them at the critical step
            tol["at_peak_step"] = next((r for r in tol["per_step"] if r["step"] == pm.step),
                                       None)
        cap = None
        if with_capacity:
            cap = capacity_search(name, _peak_at(robot, plans, scenario, name), robot.weight_n)
        out[name] = dataclasses.replace(summary, tolerances=tol, capacity=cap)
    return WalkPrediction(approaches=out, schedule=sched, payload_kg=payload_kg,
                          springs_model="default" if springs is None else springs.model,
                          prediction=pred, warnings=pred.warnings,
                          logged_lifts=logged_lift_costs(heavy, ref, footfalls, springs),
                          step_schedules=schedules)


def with_every_step(a: WalkApproach, schedules: tuple[StepSchedule, ...]) -> WalkApproach:
    """``a`` with one ``steps`` row per step of the walk, each with its body ``schedule``;
    a step not predicted gets a NaN peak, no critical joint and the reason."""
    have = {int(r["step"]): r for r in a.steps}
    rows = []
    for s in schedules:
        row = dict(have.get(s.step, {"step": s.step, "leg": s.leg,
                                     "peak_tau_ratio": float("nan"), "critical_joint": None}))
        row.update(schedule=s.schedule, schedule_reason=s.reason)
        rows.append(row)
    return dataclasses.replace(a, steps=tuple(rows))


def _peak_at(robot: Robot, plans: list[GaitPlan], scenario: Scenario, name: str
             ) -> Callable[[float], float]:
    """peak(payload kg) of approach ``name`` over the segment plans ``plans`` (body schedule
    and footfalls do not depend on the payload; the costs and the sway optima do)."""
    def peak(m: float) -> float:
        sc = dataclasses.replace(scenario, payload_kg=m, approaches=(name,),
                                 with_tolerances=False)
        peaks = [predict_plan(robot.with_payload(m), dataclasses.replace(p, payload_kg=m),
                              sc).approaches[name].peak for p in plans]
        finite = [v for v in peaks if np.isfinite(v)]
        return float(max(finite)) if finite else float("nan")

    return peak
