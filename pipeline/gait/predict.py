"""Predicted torque cost of the reference and the five optimised gaits (thesis Fig. 6.18).

In: a robot and a :class:`Scenario` (distance, heading, step length, payload, mu_s, springs,
DOF subset, approaches, granularity, worker processes), or a reference plan already made
(:func:`predict_plan`, e.g. over logged footfalls, :mod:`pipeline.gait.footfalls`). Out: a
:class:`Prediction` with, per approach, its plan, per-step optima and per-move costs
(:mod:`pipeline.gait.evaluate`), and warnings naming approaches with infeasible moves.

Approaches (names used in files and on the command line):

=====================  ===============================  ==================================
name                   body poses                        contact forces
=====================  ===============================  ==================================
reference              reference gait (ch. 3)            zero-interaction (or springs)
sway                   SQP per step on ZI cost (ch. 4)   zero-interaction (or springs)
tangential_lp          reference                         LP, f_z pinned (§6.4.1)
full_lp                reference                         LP, all components (§6.4.2)
sway_tangential_lp     SQP per step on the LP optimum    LP, f_z pinned (§6.4.3)
sway_full_lp           SQP per step on the LP optimum    LP, all components (§6.4.4)
=====================  ===============================  ==================================

Without springs every cost uses the rigid robot at the commanded pose; with springs every
approach is costed at the pose after sag, the reference and sway costs with the spring-mass
forces (unless ``force_model`` says otherwise) and the tangential LP with the springs' normal
forces (:mod:`pipeline.gait.evaluate`). The SQPs optimise the thesis' rigid costs (§4.3,
§6.3.3) at the commanded pose either way; only the costing of their plans uses the springs.
Steps are independent optimisations, so they run in ``workers`` forked processes, with the
costings, split into chunks of moves, around them (:func:`predict_plan`).
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.gait.errors import OptimisationError
from pipeline.gait.evaluate import PlanCost, evaluate_plan
from pipeline.gait.finishjobs import Costed, cost_chunk, run_finishing
from pipeline.gait.gaitdefaults import sway_min_ssm_m
from pipeline.gait.jobpool import Job
from pipeline.gait.reference import plan_reference_gait
from pipeline.gait.skeleton import GaitPlan
from pipeline.gait.slope import Slope, place_on_slope
from pipeline.gait.stepproblem import StepProblem, check_dofs
from pipeline.gait.sway import (
    DEFAULT_DOFS,
    Granularity,
    StepOptimum,
    optimise_step,
    repair_sway_plan,
    step_problems,
)
from pipeline.gait.swaylp import lp_at, optimise_step_lp
from pipeline.robot.model import Robot
from pipeline.statics.springs import Springs, default_k_n_per_m

APPROACHES = ("reference", "sway", "tangential_lp", "full_lp", "sway_tangential_lp",
              "sway_full_lp")
SWAY_APPROACHES = {"sway": None, "sway_tangential_lp": "tangential", "sway_full_lp": "full"}
FORCE_MODEL = {"reference": "zero_interaction", "sway": "zero_interaction",
               "tangential_lp": "lp_tangential", "full_lp": "lp_full",
               "sway_tangential_lp": "lp_tangential", "sway_full_lp": "lp_full"}
DEMO_PAYLOAD_KG = 192.0
"""Default payload at the chassis, a *calibrated* value: the reference gait of the thesis
scenario then peaks at 103.0 % (the thesis' 103 %), at step 4's drop waypoint (leg 1 swinging,
knee pitch of leg 2), on our assumed geometry. Without payload the assumed ATHLETE peaks at
81.5 % (step 4, not the thesis' step 5); about +0.112 % per kg. The sample logs carry no
payload: compare like with like (``payload_kg=0``)."""
PAYLOAD_NOTE = (f"default payload {DEMO_PAYLOAD_KG:g} kg is calibrated so that the reference "
                "gait of the thesis scenario peaks at the thesis' 103 % on the assumed ATHLETE "
                "geometry (81.5 % without payload); the sample logs carry no payload")
THESIS_PEAKS = {"reference": 1.03, "sway": 0.80, "tangential_lp": 0.63, "full_lp": 0.49,
                "sway_tangential_lp": 0.48, "sway_full_lp": 0.44}


@dataclass(frozen=True)
class Scenario:
    """What to predict. ``force_model`` is the model of the reference and sway costs
    (``"zero_interaction"``, the thesis' §4.3 choice, or ``"springs"``); None (default):
    ``"springs"`` when ``springs`` are given (every approach is then costed at the pose after
    sag, :mod:`pipeline.gait.evaluate`), else ``"zero_interaction"``."""

    distance_m: float | None = 5.0
    face: int = 1
    heading_rad: float | None = None
    step_length_m: float | None = None
    payload_kg: float | None = None
    """Payload at the chassis, kg; None: the robot's (:meth:`for_robot`)."""
    mu_s: float = 1.0
    springs: Springs | None = None
    dofs: tuple[str, ...] = DEFAULT_DOFS
    approaches: tuple[str, ...] = APPROACHES
    granularity: Granularity = "lift"
    force_model: str | None = None
    min_ssm_m: float | None = None
    workers: int = 2
    with_tolerances: bool = True
    slope: Slope | None = None
    """The inclined ground (:mod:`pipeline.gait.slope`); None: flat ground."""
    fast: bool = True
    """The batched paths (one IK batch per check, a step's problems and zero-interaction
    optimum shared by the sway approaches, whole-plan costings scheduled first); False: the
    plain path they replaced (a job and a zero-interaction optimum per approach and step, an
    IK call per move), kept as the reference they are tested against: same results."""
    sag_compensation: bool = False
    """The sag-compensating gait (:mod:`pipeline.gait.sagcomp`, §7.3-7.4): every approach's
    plan is compensated with the springs (default ones if none are given) before its costing,
    which then uses the spring-mass forces; a lift costs the worse of its levelled state and
    the state before the levelling (the foot unloaded, the chassis sagged)."""

    @property
    def cost_springs(self) -> Springs | None:
        """The springs of the costs: the given ones, or with sag compensation and none given
        isotropic ones of the robot file's ``[defaults] k_zz`` (4 kgf/mm if it has none,
        :func:`~pipeline.statics.springs.default_k_n_per_m`)."""
        if self.springs is None and self.sag_compensation:
            return Springs.uniform(6 if self.n_legs is None else self.n_legs,
                                   default_k_n_per_m(self.default_k_zz_n_m))
        return self.springs

    n_legs: int | None = None
    """Leg count for :attr:`cost_springs`' defaults (set by :meth:`for_robot`)."""
    default_k_zz_n_m: float | None = None
    """The robot file's ``[defaults] k_zz``, N/m, for :attr:`cost_springs` (set by
    :meth:`for_robot`)."""

    def for_robot(self, robot: Robot) -> Scenario:
        """This scenario with the robot's defaults where it leaves them None: the payload
        (:func:`default_payload_kg`), the sway optimiser's minimum SSM
        (:func:`~pipeline.gait.gaitdefaults.sway_min_ssm_m`); and the robot's leg count and
        ``[defaults] k_zz`` for :attr:`cost_springs`."""
        return dataclasses.replace(
            self, n_legs=robot.n_legs, default_k_zz_n_m=robot.default_k_zz_n_m,
            payload_kg=default_payload_kg(robot) if self.payload_kg is None else self.payload_kg,
            min_ssm_m=sway_min_ssm_m(robot) if self.min_ssm_m is None else self.min_ssm_m)

    @property
    def payload(self) -> float:
        """The payload, kg (resolved by :meth:`for_robot`)."""
        if self.payload_kg is None:
            raise OptimisationError("the scenario's payload_kg is not resolved: call "
                                    "for_robot(robot) first")
        return self.payload_kg

    @property
    def ssm_m(self) -> float:
        """The sway optimiser's minimum SSM, m (resolved by :meth:`for_robot`)."""
        if self.min_ssm_m is None:
            raise OptimisationError("the scenario's min_ssm_m is not resolved: call "
                                    "for_robot(robot) first")
        return self.min_ssm_m

    def check(self) -> None:
        """Raise OptimisationError for an unknown approach, DOF or force model."""
        bad = [a for a in self.approaches if a not in APPROACHES]
        if bad or not self.approaches:
            raise OptimisationError(f"unknown or no approaches {bad}; choose from "
                                    f"{', '.join(APPROACHES)}")
        check_dofs(self.dofs)
        if self.force_model not in (None, "zero_interaction", "springs"):
            raise OptimisationError("force_model must be 'zero_interaction' or 'springs'")
        if not np.isfinite(self.mu_s) or self.mu_s < 0:
            raise OptimisationError(f"mu_s must be >= 0, got {self.mu_s}")
        if self.payload_kg is not None and not (np.isfinite(self.payload_kg)
                                                and self.payload_kg >= 0):
            raise OptimisationError(f"payload must be >= 0 kg, got {self.payload_kg}")

    @property
    def cost_force_model(self) -> str:
        """The force model of the reference and sway costs (class docstring)."""
        if self.force_model is not None:
            return self.force_model
        return "zero_interaction" if self.cost_springs is None else "springs"

    @property
    def is_thesis_scenario(self) -> bool:
        """True for the thesis' walk (5 m out face 1, default stride, default payload, None
        being the shipped ATHLETE's): the only scenario its Fig. 6.18 peaks apply to."""
        return (self.distance_m in (None, 5.0) and self.face == 1 and self.heading_rad is None
                and self.step_length_m is None and self.payload_kg in (None, DEMO_PAYLOAD_KG)
                and self.slope is None and not self.sag_compensation)


def default_payload_kg(robot: Robot) -> float:
    """A scenario's payload when it gives none, kg: :data:`DEMO_PAYLOAD_KG` (calibrated) for
    the shipped ATHLETE, else the robot's own (its robot file's ``payload_kg``, 0 if none)."""
    return DEMO_PAYLOAD_KG if robot.is_default else float(robot.payload_kg)


@dataclass(frozen=True)
class ApproachResult:
    """One approach: its plan, per-step optima (sway approaches) and per-move costs."""

    name: str
    plan: GaitPlan
    cost: PlanCost
    optima: tuple[StepOptimum, ...]
    wall_s: float
    step_times_s: tuple[float, ...] = ()

    @property
    def peak(self) -> float:
        """Peak max torque ratio over the moves."""
        return self.cost.peak

    @property
    def mu_needed(self) -> float:
        """Largest friction coefficient any loaded foot needs over the gait (eq. 6.7)."""
        vals = [m.mu_needed for m in self.cost.moves if np.isfinite(m.mu_needed)]
        return float(max(vals)) if vals else float("nan")


@dataclass(frozen=True)
class Prediction:
    """All approaches of one scenario plus timings (s) and one warning line per approach with
    infeasible moves (:func:`approach_warnings`)."""

    scenario: Scenario
    robot_name: str
    reference: GaitPlan
    approaches: dict[str, ApproachResult]
    timings: dict[str, float] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    robot_is_default: bool = True
    slope: dict[str, Any] | None = None
    """The ``slope`` block of prediction.json (:mod:`pipeline.gait.slopereport`), or None."""

    @property
    def is_thesis_scenario(self) -> bool:
        """The thesis' walk on the shipped ATHLETE (Fig. 6.18 applies to nothing else)."""
        return self.robot_is_default and self.scenario.is_thesis_scenario


_WORK: dict[str, object] = {}


def _solve_job(step: int, only: str = "") -> dict[str, list[StepOptimum]]:
    """Worker: optimise one step for every sway approach of the scenario (or ``only`` that
    one) (data inherited through fork). The step's problems and the zero-interaction optimum
    are made once: the sway gait's optimum is the one that seeds the LP approaches'
    piecewise-smooth LP cost."""
    robot = _WORK["robot"]
    ref = _WORK["ref"]
    sc = _WORK["scenario"]
    assert isinstance(robot, Robot) and isinstance(ref, GaitPlan) and isinstance(sc, Scenario)
    probs = step_problems(robot, ref, step, sc.dofs, sc.granularity, sc.ssm_m)
    names = ["lift"] if sc.granularity == "lift" else ["lift", "drop"]
    out: dict[str, list[StepOptimum]] = {
        a: [] for a in sc.approaches if a in SWAY_APPROACHES and only in ("", a)}
    for prob, wp in zip(probs, names, strict=True):
        zi = optimise_step(prob, step, wp)
        for name, got in out.items():
            variant = SWAY_APPROACHES[name]
            got.append(zi if variant is None else optimise_step_lp(
                prob, step, wp, variant=variant, mu_s=sc.mu_s,
                x0=zi.offset[list(prob.dof_idx)]))
    return out


def _lp_recost(variant: str, mu_s: float) -> Callable[[StepProblem, np.ndarray], float]:
    def recost(prob: StepProblem, theta: np.ndarray) -> float:
        sol = lp_at(prob, prob.evaluate(theta), variant, mu_s)
        return sol.t if sol.status == "optimal" else float("nan")

    return recost


def _repair(robot: Robot, ref: GaitPlan, sc: Scenario, name: str,
            optima: list[StepOptimum]) -> tuple[GaitPlan, list[StepOptimum]]:
    """The plan of sway approach ``name`` from its optima, made executable
    (:func:`~pipeline.gait.sway.repair_sway_plan`)."""
    variant = SWAY_APPROACHES[name]
    recost = None if variant is None else _lp_recost(variant, sc.mu_s)
    return repair_sway_plan(robot, ref, optima, sc.granularity, sc.dofs, sc.ssm_m, kind=name,
                            recost=recost, batched=sc.fast,
                            allow_unreachable=sc.slope is not None)


def costed(robot: Robot, sc: Scenario, name: str) -> Costed:
    """The force model and springs approach ``name`` is costed with (module docstring)."""
    model = FORCE_MODEL[name]
    if model == "zero_interaction":
        model = sc.cost_force_model
    springs = sc.cost_springs
    if model == "springs" and springs is None:
        springs = Springs.uniform(robot.n_legs)
    return Costed(model=model, springs=springs, sway=name in SWAY_APPROACHES)


def _finish_job(name: str) -> ApproachResult:
    """Worker: assemble (sway approaches: repair) and evaluate one approach."""
    robot, ref, sc = _WORK["robot"], _WORK["ref"], _WORK["scenario"]
    optima = _WORK.get("optima", {})
    assert isinstance(robot, Robot) and isinstance(ref, GaitPlan) and isinstance(sc, Scenario)
    assert isinstance(optima, dict)
    t0 = time.perf_counter()
    opt: tuple[StepOptimum, ...] = tuple(optima.get(name, ()))
    plan = ref
    if name in SWAY_APPROACHES:
        plan, opt_list = _repair(robot, ref, sc, name, list(opt))
        opt = tuple(opt_list)
    model = FORCE_MODEL[name]
    if model == "zero_interaction":
        model = sc.cost_force_model
    springs = sc.cost_springs
    if sc.sag_compensation and springs is not None:
        from pipeline.gait.sagcomp import compensate_plan

        plan, mismatch = compensate_plan(robot, plan, springs)
    cost = evaluate_plan(robot, plan, model, mu_s=sc.mu_s, springs=springs,
                         with_tolerances=sc.with_tolerances, batched=sc.fast)
    if sc.sag_compensation and springs is not None:
        from pipeline.gait.sagcomp import before_levelling_plan, mark_unheld, worst_state_cost

        before = evaluate_plan(robot, before_levelling_plan(robot, plan), model, mu_s=sc.mu_s,
                               springs=springs, with_tolerances=sc.with_tolerances,
                               batched=sc.fast)
        cost = mark_unheld(worst_state_cost(cost, before), mismatch)
    return ApproachResult(name=name, plan=plan, cost=cost, optima=opt,
                          wall_s=time.perf_counter() - t0 + sum(o.wall_s for o in opt),
                          step_times_s=tuple(o.wall_s for o in opt))


def _pool_job(job: Job) -> Any:
    """Worker of the chunked costing (:mod:`pipeline.gait.finishjobs`): an optimisation
    ("opt", args (step,)), a sway plan's repair, the costing of a chunk of moves or of a
    whole plan; the last three with their wall time."""
    robot, ref, sc, how = _WORK["robot"], _WORK["ref"], _WORK["scenario"], _WORK["costed"]
    assert isinstance(robot, Robot) and isinstance(ref, GaitPlan) and isinstance(sc, Scenario)
    assert isinstance(how, dict)
    if job.kind == "opt":
        return _solve_job(job.args[0])
    t0 = time.perf_counter()
    c = how[job.name]
    if job.kind == "repair":
        plan, opt = _repair(robot, ref, sc, job.name, list(job.args[0]))
        return plan, opt, time.perf_counter() - t0
    if job.kind == "whole":
        cost = evaluate_plan(robot, job.args[0], c.model, mu_s=sc.mu_s, springs=c.springs,
                             with_tolerances=sc.with_tolerances)
        return cost, time.perf_counter() - t0
    _, n_warm, plan, group = job.args
    return (cost_chunk(robot, plan, n_warm, group, mu_s=sc.mu_s,
                       with_tolerances=sc.with_tolerances), time.perf_counter() - t0)


def _predict_pooled(robot: Robot, ref: GaitPlan, scenario: Scenario,
                    progress: Callable[[str, int, int], None] | None
                    ) -> tuple[dict[str, ApproachResult], dict[str, float]]:
    """Every approach through one pool (:func:`~pipeline.gait.finishjobs.run_finishing`)."""
    how = {a: costed(robot, scenario, a) for a in scenario.approaches}
    n_opt = ref.n_steps if any(c.sway for c in how.values()) else 0
    _WORK["costed"] = how
    fin, timings = run_finishing(ref, how, n_opt, _pool_job, scenario.workers, progress)
    out = {}
    for a in scenario.approaches:
        opt = tuple(fin.optima.get(a, ())) if a in SWAY_APPROACHES else ()
        out[a] = ApproachResult(name=a, plan=fin.plans[a], cost=fin.cost(a), optima=opt,
                                wall_s=fin.wall_s.get(a, 0.0) + sum(o.wall_s for o in opt),
                                step_times_s=tuple(o.wall_s for o in opt))
    return out, timings


def _job(job: tuple[str, str, int]) -> dict[str, list[StepOptimum]] | ApproachResult:
    """Worker dispatch: ("opt", "" (every sway approach) or one, step) or ("finish",
    approach, 0)."""
    kind, name, step = job
    return _solve_job(step, name) if kind == "opt" else _finish_job(name)


def _run(jobs: list[tuple[str, str, int]], workers: int, stage: str,
         progress: Callable[[str, int, int], None] | None) -> list[object]:
    """Run ``jobs`` in ``workers`` forked processes (inline if 1), in order."""
    out: list[object] = []
    if workers > 1 and len(jobs) > 1:
        ctx = multiprocessing.get_context("fork")
        with ctx.Pool(min(workers, len(jobs))) as pool:
            for res in pool.imap(_job, jobs, chunksize=1):
                out.append(res)
                if progress:
                    progress(stage, len(out), len(jobs))
    else:
        for job in jobs:
            out.append(_job(job))
            if progress:
                progress(stage, len(out), len(jobs))
    return out


def predict(robot: Robot, scenario: Scenario,
            progress: Callable[[str, int, int], None] | None = None) -> Prediction:
    """Plan the reference gait of ``scenario`` and run every approach on it
    (:func:`predict_plan`). ``robot`` is without payload (the scenario's is added)."""
    scenario.check()
    scenario = scenario.for_robot(robot)
    t0 = time.perf_counter()
    heavy = robot.with_payload(scenario.payload)
    ref = plan_reference_gait(heavy, distance_m=scenario.distance_m, face=scenario.face,
                              heading_rad=scenario.heading_rad,
                              step_length_m=scenario.step_length_m)
    slope_plan = None
    if scenario.slope is not None:
        slope_plan = place_on_slope(heavy, ref, scenario.slope)
        ref = slope_plan.plan
    t_plan = time.perf_counter() - t0
    pred = predict_plan(heavy, ref, scenario, progress)
    if slope_plan is not None:
        from pipeline.gait.slopereport import slope_report

        apps, doc = slope_report(heavy, slope_plan, pred.approaches)
        pred = dataclasses.replace(pred, approaches=apps, slope=doc,
                                   warnings=approach_warnings(apps))
    pred.timings["reference_plan_s"] = t_plan
    pred.timings["total_s"] += t_plan
    return pred


def approach_warnings(approaches: dict[str, ApproachResult]) -> tuple[str, ...]:
    """One line per approach with moves that have no valid force solution (module
    docstring of :mod:`pipeline.gait.evaluate`): the peak of such an approach is over the
    feasible moves only, or NaN when none is feasible."""
    out = []
    for name, a in approaches.items():
        bad = [m for m in a.cost.moves if m.infeasible]
        if not bad:
            continue
        if len(bad) == len(a.cost.moves):
            out.append(f"{name}: infeasible on every move ({bad[0].reason}); no peak")
        else:
            out.append(f"{name}: {len(bad)} of {len(a.cost.moves)} moves infeasible (first: "
                       f"move {bad[0].index} {bad[0].label}, {bad[0].reason}); the peak is over "
                       "the feasible moves only")
    return tuple(out)


def predict_plan(robot: Robot, ref: GaitPlan, scenario: Scenario,
                 progress: Callable[[str, int, int], None] | None = None) -> Prediction:
    """Run every approach of ``scenario`` on the reference plan ``ref`` (module docstring).

    ``robot`` already carries the payload ``ref`` was planned with (``scenario.payload_kg``
    is not added again); the scenario's distance, face, heading and stride are not used.
    One pool of ``workers`` processes runs every step's optimisation (stage "optimise") and
    the costings in chunks of moves around them (:mod:`pipeline.gait.finishjobs`; stage
    "evaluate", reported in approaches once the optimisations are done): the reference-plan
    approaches' from the start, each sway approach's once its plan is assembled and repaired
    (:func:`~pipeline.gait.sway.repair_sway_plan`). With ``fast`` False or sag compensation,
    the plain path: the optimisations, then each approach costed whole in one job.
    """
    scenario.check()
    scenario = scenario.for_robot(robot)
    t_all = time.perf_counter()
    if scenario.fast and not scenario.sag_compensation:
        _WORK.update(robot=robot, ref=ref, scenario=scenario)
        try:
            results, times = _predict_pooled(robot, ref, scenario, progress)
        finally:
            _WORK.clear()
        times["total_s"] = time.perf_counter() - t_all
        return Prediction(scenario=scenario, robot_name=robot.name, reference=ref,
                          approaches=results, timings=times,
                          warnings=approach_warnings(results),
                          robot_is_default=robot.is_default)
    timings: dict[str, float] = {}
    sway_names = [a for a in scenario.approaches if a in SWAY_APPROACHES]
    plain = [a for a in scenario.approaches if a not in SWAY_APPROACHES]
    # the approaches costed whole (one long job each) first, so the short per-step jobs
    # fill the workers around them instead of leaving one worker idle at the end
    jobs = [("finish", a, 0) for a in plain]
    if scenario.fast and sway_names:
        jobs += [("opt", "", s) for s in range(1, ref.n_steps + 1)]
    elif not scenario.fast:  # the plain path: a job per approach and step, costings last
        jobs = [("opt", a, s) for a in sway_names for s in range(1, ref.n_steps + 1)] + jobs
    optima: dict[str, list[StepOptimum]] = {a: [] for a in sway_names}
    done: dict[str, ApproachResult] = {}
    t0 = time.perf_counter()
    _WORK.update(robot=robot, ref=ref, scenario=scenario)
    try:
        for job, res in zip(jobs, _run(jobs, scenario.workers, "optimise", progress),
                            strict=True):
            if isinstance(res, ApproachResult):
                done[job[1]] = res
            else:
                assert isinstance(res, dict)
                for name, got in res.items():
                    optima[name].extend(got)
        timings["optimise_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        _WORK["optima"] = optima
        finish = [("finish", a, 0) for a in sway_names]
        for job, res in zip(finish, _run(finish, scenario.workers, "evaluate", progress),
                            strict=True):
            assert isinstance(res, ApproachResult)
            done[job[1]] = res
        timings["evaluate_s"] = time.perf_counter() - t0
    finally:
        _WORK.clear()
    timings["total_s"] = time.perf_counter() - t_all
    results = {a: done[a] for a in scenario.approaches}
    return Prediction(scenario=scenario, robot_name=robot.name, reference=ref,
                      approaches=results, timings=timings,
                      warnings=approach_warnings(results), robot_is_default=robot.is_default)
