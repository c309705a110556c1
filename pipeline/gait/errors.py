"""Errors of the gait stage (planning, optimisation, prediction).

In: nothing. Out: one base class, :class:`GaitError`, below :class:`~pipeline.errors.SwaylabError`,
and its refinements. Messages name the step, move or leg and say what to change.
"""

from __future__ import annotations

from typing import Any

from pipeline.errors import SwaylabError


class GaitError(SwaylabError):
    """Base of every error the gait stage raises deliberately."""


class GaitPlanningError(GaitError):
    """A gait request that has no statically-stable, reachable skeleton (bad distance,
    heading, step length, or an unreachable/unstable move)."""


class OptimisationError(GaitError):
    """A sway or LP problem that is malformed (e.g. an empty DOF subset)."""


class FootfallsError(GaitError):
    """Logged footfalls that cannot be a walk (wrong shapes, a leg that does not exist,
    infinities, a zero quaternion) or that no reference body schedule makes reachable and
    stable."""


class NoPredictableStepError(FootfallsError):
    """A walk of which no step can be predicted: every step's body schedule is
    ``unreachable``. ``schedules``: the per-step
    :class:`~pipeline.gait.walkschedule.StepSchedule` with each reason (a result of the walk,
    which the main job reports step by step, not a failure)."""

    def __init__(self, message: str, schedules: tuple[Any, ...]) -> None:
        super().__init__(message)
        self.schedules = schedules


class SlopeError(GaitError):
    """A slope the gait cannot be planned on: an angle that is not a finite number in the
    accepted range, a heading that is not finite, or a start stance on it that tips (NESM <= 0)
    or that a leg cannot reach."""
