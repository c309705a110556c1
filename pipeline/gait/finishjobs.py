"""The costing of a prediction's approaches split into jobs of a few moves each.

In: the reference plan, per approach its force model and springs (``Costed``), whether it is a
sway approach; then, as the jobs end, their results. Out: the jobs to run
(:class:`~pipeline.gait.jobpool.Job`) and, once all ended, per approach its plan, optima and
:class:`~pipeline.gait.evaluate.PlanCost`: the very costs of one
:func:`~pipeline.gait.evaluate.evaluate_plan` over the whole plan (tested), the moves in order.

Jobs and what they wait for (a lower rank runs first; the costings of the approaches that
need no optimisation fill the workers around the rest):

* ``repair`` (rank 1, a sway approach, once every step's optimum is in): the plan assembled
  and repaired (:func:`~pipeline.gait.sway.repair_sway_plan`: backing a step off can reach
  back to the step before, so it takes the whole plan);
* ``cost`` (rank 2 for a sway approach, 3 otherwise): the moves ``lo:hi`` of a plan
  (:func:`chunk_moves` of them), their geometry (:func:`~pipeline.gait.evaluate.
  plan_geometry`, per move) and their costs (:func:`~pipeline.gait.evaluate.cost_moves`) for
  every approach costed on that plan and geometry (the reference plan's approaches share
  one). The geometry is computed in the worker from the plan's waypoints, not sent: its
  arrays keep the memory layout of the whole plan's costing, so its sums round alike;
* ``whole`` (rank 2): the rare plan with a move no spring solution exists for (fewer than
  three feet that can touch): the whole plan's costing flags every move, so it is costed
  whole, as before.

The LP approaches' LPs are warm-started from the previous move of the same shape
(:class:`~pipeline.gait.lp.LPWorkspace`); a chunk first solves the run of moves of its first
move's shape before it (at most :data:`WARM_MOVES`, their costs dropped) so that its first LP
starts from the basis it starts from in the whole plan's costing; its geometry starts at a
multiple of :data:`ALIGN_MOVES`.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.errors import StaticsError
from pipeline.gait.evaluate import MoveCost, PlanCost, cost_moves, plan_geometry
from pipeline.gait.jobpool import Job, run_jobs
from pipeline.gait.skeleton import GaitPlan
from pipeline.robot.model import Robot
from pipeline.statics.springs import Springs

CHUNK_MOVES = 48
"""Least moves per costing job (about 12 steps: a fraction of a second)."""
CHUNKS_PER_PLAN = 16
"""Costing jobs of a long plan (:func:`chunk_moves`)."""
WARM_MOVES = 4
"""Moves before a chunk solved only to warm its first LP (module docstring)."""
ALIGN_MOVES = 8
"""A chunk's geometry starts at a multiple of this many moves and holds at least as many (its
warm-up extended back): numpy's vector loops then meet every move at the place they meet it
in the whole plan's batch, so the batched spring solution rounds alike (a batch of one or
three poses does not round as the whole plan's)."""


@dataclass(frozen=True)
class Costed:
    """How one approach is costed: force model, springs (None: rigid), sway or not."""

    model: str
    springs: Springs | None
    sway: bool


def geometry_key(c: Costed) -> str:
    """Which geometry of a plan an approach is costed on (:func:`plan_geometry`)."""
    return "rigid" if c.model == "zero_interaction" or c.springs is None else "springs"


def cost_chunk(robot: Robot, plan: GaitPlan, n_warm: int, how: dict[str, Costed], *,
               mu_s: float, with_tolerances: bool) -> dict[str, PlanCost | None]:
    """Per approach of ``how`` (all costed on one geometry, :func:`geometry_key`), the costs
    of the moves of ``plan`` (moves of a plan) but its first ``n_warm`` (the LP warm-up and
    alignment, module docstring); None if a move has no spring solution at all (the plan is
    then costed whole)."""
    c0 = next(iter(how.values()))
    try:
        st = plan_geometry(robot, plan, None if geometry_key(c0) == "rigid" else c0.springs,
                           strict=True)
    except StaticsError:
        return dict.fromkeys(how)
    out: dict[str, PlanCost | None] = {}
    for name, c in how.items():
        got = cost_moves(robot, plan, st, c.model, mu_s=mu_s, springs=c.springs,
                         with_tolerances=with_tolerances)
        n_lp = int(np.count_nonzero(st.ok[:n_warm])) if c.model.startswith("lp") else 0
        out[name] = PlanCost(moves=got.moves[n_warm:], lp_times_s=got.lp_times_s[n_lp:])
    return out


def chunk_moves(n_moves: int) -> int:
    """Moves per costing job of a plan of ``n_moves``: :data:`CHUNK_MOVES`, or on a long plan
    a :data:`CHUNKS_PER_PLAN`-th of it (each job computes its geometry: fewer, longer jobs
    spend less on the spring solution's fixed cost), a multiple of :data:`ALIGN_MOVES`."""
    n = max(CHUNK_MOVES, -(-n_moves // CHUNKS_PER_PLAN))
    return n + (-n) % ALIGN_MOVES


def warm_start(plan: GaitPlan, lo: int) -> int:
    """The first move a chunk starting at ``lo`` solves: back over the moves with as many
    loaded feet as move ``lo`` (the LP's shape), at most :data:`WARM_MOVES`."""
    def n_loaded(i: int) -> int:
        return int(np.count_nonzero(plan.moves[i].goal.lift_m <= 0))

    w = lo
    while w > 0 and lo - w < WARM_MOVES and n_loaded(w - 1) == n_loaded(lo):
        w -= 1
    return w


@dataclass
class Finishing:
    """The parent's record of the costing (module docstring); :meth:`start` gives the first
    jobs, :meth:`then` takes each result and gives the jobs it makes ready."""

    ref: GaitPlan
    costed: dict[str, Costed]
    n_opt_jobs: int
    plans: dict[str, GaitPlan] = field(default_factory=dict)
    optima: dict[str, list[Any]] = field(default_factory=dict)
    parts: dict[str, dict[int, PlanCost]] = field(default_factory=dict)
    wall_s: dict[str, float] = field(default_factory=dict)
    whole: set[str] = field(default_factory=set)
    n_parts: dict[str, int] = field(default_factory=dict)
    opt_done: int = 0

    def start(self) -> list[Job]:
        """The costing jobs of the approaches without optimisation (and, without steps to
        optimise, the repairs; the optimisations are the caller's)."""
        groups: dict[str, list[str]] = {}
        for name, c in self.costed.items():
            if not c.sway:
                self.plans[name] = self.ref
                groups.setdefault(geometry_key(c), []).append(name)
        out = [j for names in groups.values() for j in self.chunks(names)]
        if self.n_opt_jobs == 0:
            out += self.repairs()
        return out

    def repairs(self) -> list[Job]:
        """The repair jobs of the sway approaches (every optimum in)."""
        return [Job("repair", n, 1, (self.optima.get(n, []),))
                for n, c in self.costed.items() if c.sway]

    def chunks(self, names: list[str]) -> list[Job]:
        """The costing jobs of the approaches ``names``, of one plan and geometry (its plan
        known); the job's name is the first of them."""
        plan = self.plans[names[0]]
        how = {n: self.costed[n] for n in names}
        lp = any(c.model.startswith("lp") for c in how.values())
        size = chunk_moves(len(plan.moves))
        out = []
        for lo in range(0, len(plan.moves), size):
            hi = min(lo + size, len(plan.moves))
            w = warm_start(plan, lo) if lp else lo
            w -= w % ALIGN_MOVES
            if hi - w < ALIGN_MOVES:  # no batch of a few poses (they round otherwise)
                w = max(0, w - ALIGN_MOVES)
            sub = dataclasses.replace(plan, moves=plan.moves[w:hi])
            rank = 2 if how[names[0]].sway else 3
            out.append(Job("cost", names[0], rank, (lo, lo - w, sub, how)))
        for n in names:
            self.parts[n] = {}
            self.n_parts[n] = len(out)
        return out

    def then(self, job: Job, res: Any) -> list[Job]:
        """Record one job's result (module docstring); the jobs it makes ready."""
        if job.kind == "opt":
            for name, got in res.items():
                self.optima.setdefault(name, []).extend(got)
            self.opt_done += 1
            return self.repairs() if self.opt_done == self.n_opt_jobs else []
        if job.kind == "repair":
            plan, opt, wall = res
            self.plans[job.name], self.optima[job.name] = plan, opt
            self.wall_s[job.name] = self.wall_s.get(job.name, 0.0) + wall
            return self.chunks([job.name])
        got, wall = res
        if job.kind == "whole":
            self.wall_s[job.name] = self.wall_s.get(job.name, 0.0) + wall
            self.parts[job.name] = {-1: got}
            return []
        out = []
        for name, cost in got.items():
            self.wall_s[name] = self.wall_s.get(name, 0.0) + wall / len(got)
            if name in self.whole:
                continue
            if cost is None:
                self.whole.add(name)
                out.append(Job("whole", name, 2, (self.plans[name],)))
            else:
                self.parts[name][job.args[0]] = cost
        return out

    def complete(self, name: str) -> bool:
        """Every chunk of approach ``name`` is costed."""
        parts = self.parts.get(name)
        if parts is None or name not in self.plans:
            return False
        if name in self.whole:
            return -1 in parts
        return len(parts) == self.n_parts[name]

    def cost(self, name: str) -> PlanCost:
        """The approach's :class:`PlanCost`, its chunks joined in order."""
        parts = [self.parts[name][lo] for lo in sorted(self.parts[name])]
        moves: tuple[MoveCost, ...] = tuple(m for p in parts for m in p.moves)
        return PlanCost(moves=moves, lp_times_s=tuple(t for p in parts for t in p.lp_times_s))


def run_finishing(ref: GaitPlan, how: dict[str, Costed], n_opt: int,
                  work: Callable[[Job], Any], workers: int,
                  progress: Callable[[str, int, int], None] | None
                  ) -> tuple[Finishing, dict[str, float]]:
    """Run the ``n_opt`` step optimisations (jobs "opt", args (step,)) and every approach's
    costing through ``work`` on ``workers`` processes (:func:`~pipeline.gait.jobpool.
    run_jobs`); the :class:`Finishing` holding the results and the timings ``optimise_s``
    (until the last optimisation) and ``evaluate_s`` (the rest). ``progress`` reports the
    stage "optimise" (steps done) and, once it is over, "evaluate" (approaches costed)."""
    fin = Finishing(ref=ref, costed=how, n_opt_jobs=n_opt)
    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    done: list[str] = []

    def then(job: Job, res: Any) -> list[Job]:
        new = fin.then(job, res)
        if job.kind == "opt":
            if progress:
                progress("optimise", fin.opt_done, n_opt)
            if fin.opt_done == n_opt:
                timings["optimise_s"] = time.perf_counter() - t0
                if progress and done:
                    progress("evaluate", len(done), len(how))
        else:
            now = [n for n in how if n not in done and fin.complete(n)]
            done.extend(now)
            if progress and now and fin.opt_done == n_opt:
                progress("evaluate", len(done), len(how))
        return new

    first = fin.start() + [Job("opt", "", 0, (s,)) for s in range(1, n_opt + 1)]
    run_jobs(first, work, then, workers)
    timings.setdefault("optimise_s", 0.0)
    timings["evaluate_s"] = time.perf_counter() - t0 - timings["optimise_s"]
    return fin, timings
