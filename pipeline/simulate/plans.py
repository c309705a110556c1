"""Which plan a simulated run executes: the first N steps of the reference or sway gait of the
default scenario (5 m out face 1, thesis §4.5.3), or the calibration routine.

In: a :class:`~pipeline.robot.model.Robot` (with payload), a gait name, a step count and the
springs (the sway optimiser may use them). Out: a :class:`~pipeline.gait.skeleton.GaitPlan`.
The gait planners live in :mod:`pipeline.gait`; this module only selects and truncates.
"""

from __future__ import annotations

import dataclasses

from pipeline.errors import SwaylabError
from pipeline.gait.skeleton import GaitPlan
from pipeline.robot.model import Robot
from pipeline.simulate.calibration_routine import CALIBRATION_KIND, calibration_plan
from pipeline.simulate.errors import PlanExecutionError, SimulationConfigError
from pipeline.statics.springs import Springs

GAITS: tuple[str, ...] = ("reference", "sway", CALIBRATION_KIND)
DEFAULT_STEPS = 8
"""The thesis' Mars Yard experiment covered the first steps of the 5 m walk; 8 includes the
critical step 5."""


def first_steps(plan: GaitPlan, n_steps: int) -> GaitPlan:
    """``plan`` cut after step ``n_steps`` (moves with step <= n_steps, in order)."""
    available = max((m.step for m in plan.moves), default=0)
    if n_steps < 1 or n_steps > available:
        raise SimulationConfigError(
            f"--steps must lie in 1..{available} for the {plan.kind} gait, got {n_steps}"
        )
    return dataclasses.replace(plan, moves=tuple(m for m in plan.moves if m.step <= n_steps))


def build_plan(robot: Robot, gait: str, *, n_steps: int = DEFAULT_STEPS,
               springs: Springs | None = None) -> GaitPlan:
    """The plan of one run (module docstring); planner failures become PlanExecutionError."""
    if gait not in GAITS:
        raise SimulationConfigError(f"unknown gait {gait!r}; use one of {GAITS}")
    if gait == CALIBRATION_KIND:
        return calibration_plan(robot)
    from pipeline.gait import plan_reference_gait, plan_sway_gait

    try:
        reference = first_steps(plan_reference_gait(robot), n_steps)
        if gait == "reference":
            return reference
        return plan_sway_gait(robot, reference, springs=springs)
    except SimulationConfigError:
        raise
    except SwaylabError as err:
        raise PlanExecutionError(f"planning the {gait} gait failed: {err}") from err
