"""Errors of the gait stage (planning, optimisation, prediction).

In: nothing. Out: one base class, :class:`GaitError`, below :class:`~pipeline.errors.SwaylabError`,
and its refinements. Messages name the step, move or leg and say what to change.
"""

from __future__ import annotations

from pipeline.errors import SwaylabError


class GaitError(SwaylabError):
    """Base of every error the gait stage raises deliberately."""


class GaitPlanningError(GaitError):
    """A gait request that has no statically-stable, reachable skeleton (bad distance,
    heading, step length, or an unreachable/unstable move)."""


class OptimisationError(GaitError):
    """A sway or LP problem that is malformed (e.g. an empty DOF subset)."""


class FootfallsError(GaitError):
    """Logged footfalls that cannot be a walk (wrong shapes, a leg that does not exist, NaN,
    a zero quaternion) or that no reference body schedule makes reachable and stable."""
