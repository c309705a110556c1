"""Errors of :mod:`reports`: every failure of reading ``results.json`` and rendering it is typed.

Each message names the file, field or item concerned and what to do; the CLI prints it as
one line on stderr and exits 1.
"""

from __future__ import annotations

from pipeline.errors import OneLineError


class ReportError(OneLineError):
    """Base of every failure of the report package."""


class ResultsFileError(ReportError):
    """A ``results.json`` that cannot be read or does not follow the schema."""


class RenderError(ReportError):
    """The HTML or PDF could not be produced from a valid ``results.json``."""


class RobotMismatchError(ReportError):
    """``swaylab report DIR --robot FILE`` where DIR's results were made for another robot."""
