"""Errors of :mod:`pipeline.simulate` (the field-log simulator).

One base, :class:`SimulateError`; messages name the option, file or move and say what to do.
Log-writing failures keep :mod:`pipeline.logio`'s own errors (they are ``OutputError``s).
"""

from __future__ import annotations

from pipeline.errors import OutputError, SwaylabError, UsageError


class SimulateError(SwaylabError):
    """Base of every deliberate simulator failure."""


class SimulationConfigError(SimulateError, UsageError):
    """A simulation setting that cannot be used (negative noise, zero rate...): exit code 2."""


class PlanExecutionError(SimulateError):
    """A gait plan or calibration routine that cannot be executed (IK or statics fail)."""


class SidecarError(SimulateError, OutputError):
    """A truth sidecar that cannot be written or read."""
