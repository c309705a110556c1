"""Errors of :mod:`pipeline.estimate`: every deliberate failure is an :class:`EstimateError`.

Messages name the joint, leg, key or file concerned and say what to do; the CLI prints them
as one line on stderr and exits 1.
"""

from __future__ import annotations

from pipeline.errors import InputValueError, OutputError, SwaylabError


class EstimateError(SwaylabError):
    """Base of every estimate-stage failure."""


class JointMismatchError(EstimateError):
    """The telemetry does not carry the robot's joints (a log of another robot)."""


class TelemetryValueError(EstimateError, InputValueError):
    """Telemetry arrays that cannot be estimated from (too short, wrong shapes, bad times)."""


class EstimateOptionError(EstimateError, InputValueError):
    """An estimate option outside its choices (the ground model)."""


class EstimateFileError(EstimateError, OutputError):
    """An estimate directory that cannot be written or read back."""
