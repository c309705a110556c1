"""The error hierarchy of swaylab.

Every failure the package raises on purpose is a :class:`SwaylabError`; each stage has one
base class below it, and sub-packages may refine those in their own ``errors`` module.
Messages name the offending file, field or item and say what to do. The CLI prints
``str(error)`` as one line on stderr and exits non-zero.
"""

from __future__ import annotations


class SwaylabError(Exception):
    """Base of every error swaylab raises deliberately."""

    exit_code: int = 1


class OneLineError(SwaylabError):
    """A SwaylabError whose message is always one line (whitespace runs collapsed): the base
    of the packages that assemble messages from several parts (the main job, the report)."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(message.split()))


class UsageError(SwaylabError):
    """A command line or option that cannot be acted on (exit code 2)."""

    exit_code = 2


class RobotModelError(SwaylabError):
    """A URDF or robot config that cannot form a walking-robot model."""


class InputValueError(SwaylabError, ValueError):
    """Numeric input that is malformed: wrong shape, NaN/inf, zero-norm quaternion."""


class KinematicsError(SwaylabError):
    """A kinematic request that has no answer, e.g. an unreachable foot target."""


class UnreachableError(KinematicsError):
    """A contact-point target outside a leg's workspace or joint limits."""


class StaticsError(SwaylabError):
    """A statics problem that cannot be solved (too few loaded feet, bad springs)."""


class SpringsError(StaticsError):
    """A spring-constant set that is malformed (non-positive stiffness, wrong leg count)."""


class OutputError(SwaylabError):
    """An output path that cannot be written (exists, unwritable, outside the output dir)."""
