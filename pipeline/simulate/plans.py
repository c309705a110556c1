"""Which plan a simulated run executes: the first N steps of the reference or sway gait of the
default scenario (5 m out face 1, thesis §4.5.3), or the calibration routine (ATHLETE's of
:mod:`pipeline.simulate.calibration_routine`; any other robot's from its stand,
:mod:`pipeline.simulate.stand_routine`).

In: a :class:`~pipeline.robot.model.Robot` (with payload), a gait name, a step count and the
springs (the sway optimiser may use them). Out: a :class:`~pipeline.gait.skeleton.GaitPlan`.
The gait planners live in :mod:`pipeline.gait`; this module only selects and truncates.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from calibration.rig import is_athlete
from pipeline.errors import SwaylabError
from pipeline.gait.skeleton import GaitPlan, Waypoint
from pipeline.robot.model import Robot
from pipeline.simulate.calibration_routine import CALIBRATION_KIND, calibration_plan
from pipeline.simulate.errors import PlanExecutionError, SimulationConfigError
from pipeline.simulate.stand_routine import stand_calibration_plan
from pipeline.statics.springs import Springs

GAITS: tuple[str, ...] = ("reference", "sway", CALIBRATION_KIND)
FOOTFALL_GRID_M = 0.01
"""Footfalls closer than this horizontally are the same footfall (:func:`footfall_key`)."""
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


def footfall_key(xy_m: np.ndarray) -> tuple[int, int]:
    """A footfall's identity from its horizontal position (m): rounded to FOOTFALL_GRID_M."""
    return (round(float(xy_m[0]) / FOOTFALL_GRID_M), round(float(xy_m[1]) / FOOTFALL_GRID_M))


def on_uneven_ground(plan: GaitPlan, ground_z_m: Callable[[int, np.ndarray], float]
                     ) -> GaitPlan:
    """``plan`` executed on uneven ground: every footfall of every foot raised by its own
    ground height ``ground_z_m(leg, xy)`` (m, {W}; leg 1-based, xy (2,) m the footfall's
    horizontal position), the lift heights kept (so a foot lifted 0.1 m over a footfall
    20 mm up peaks at 0.12 m). The waypoints' joint angles stay the IK reference; the
    simulator solves the IK of the raised targets (:mod:`pipeline.simulate.trajectory` takes
    the ground under a foot as its target height minus its lift height). A foot in the air
    is over the footfall it left (a lift) or the one it reaches (swing end, plant): the
    plans of :mod:`pipeline.gait` lift and plant vertically."""
    def raised(w: Waypoint) -> Waypoint:
        c = w.contacts_world_m.copy()
        for i in range(len(c)):
            c[i, 2] += ground_z_m(i + 1, c[i, :2])
        return dataclasses.replace(w, contacts_world_m=c)

    moves = tuple(dataclasses.replace(m, start=raised(m.start), goal=raised(m.goal))
                  for m in plan.moves)
    return dataclasses.replace(plan, moves=moves)


def build_plan(robot: Robot, gait: str, *, n_steps: int = DEFAULT_STEPS,
               springs: Springs | None = None) -> GaitPlan:
    """The plan of one run (module docstring); planner failures become PlanExecutionError."""
    if gait not in GAITS:
        raise SimulationConfigError(f"unknown gait {gait!r}; use one of {GAITS}")
    if gait == CALIBRATION_KIND:
        if is_athlete(robot):
            return calibration_plan(robot)
        return stand_calibration_plan(robot)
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
