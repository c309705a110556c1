"""Errors of :mod:`reports`: every failure of the report and of ``swaylab run`` is typed.

Each message names the file, field or item concerned and what to do; the CLI prints it as
one line on stderr and exits 1.
"""

from __future__ import annotations

from pipeline.errors import SwaylabError


class ReportError(SwaylabError):
    """Base of every failure of the report package."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(message.split()))  # always one line


class ResultsFileError(ReportError):
    """A ``results.json`` that cannot be read or does not follow the schema."""


class RenderError(ReportError):
    """The HTML or PDF could not be produced from a valid ``results.json``."""


class RunInputError(ReportError):
    """Inputs of ``swaylab run`` that cannot be used together (logs of different robots,
    missing sample logs, a walk with no steps)."""


class SampleLogsNotFoundError(RunInputError):
    """The shipped sample logs cannot be found beside the installed swaylab."""


class IncompleteRunError(ReportError):
    """One or more stages failed; the report was written and says what failed."""
