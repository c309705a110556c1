"""Errors of :mod:`calibration`: every deliberate failure is a :class:`CalibrationError`.

Messages name the file, key, hold, sensor or parameter concerned and say what to do; the CLI
prints them as one line on stderr and exits 1.
"""

from __future__ import annotations

from typing import Any

from pipeline.errors import InputValueError, SwaylabError


class CalibrationError(SwaylabError):
    """Base of every calibration failure."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(message.split()))  # always one line


class RigFileError(CalibrationError, InputValueError):
    """A rig TOML file that is missing, unreadable or malformed (names the key)."""


class NoHoldsError(CalibrationError):
    """The log has no still hold long enough to average (or too few to fit)."""


class CalibrationModeError(CalibrationError):
    """The requested mode needs sensors the log does not hold (no lasers, no IMU)."""


class SensorRangeError(CalibrationError):
    """Calibration readings outside their plausible range (names the sensor and hold)."""


class FitError(CalibrationError):
    """The spring-mass model cannot be fitted (no solution, no convergence)."""


class UnidentifiedError(CalibrationError):
    """The holds cannot separate some constants; ``calibration`` carries the flagged result
    (per-foot values are written only with ``allow_unidentified``)."""

    def __init__(self, message: str, calibration: Any = None) -> None:
        super().__init__(message)
        self.calibration = calibration
