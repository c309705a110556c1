"""Errors of :mod:`pipeline.job` (``swaylab run``): inputs that cannot form one run, and a run
some of whose stages failed.

Each message names the file, field or item concerned and what to do; the CLI prints it as
one line on stderr and exits 1.
"""

from __future__ import annotations

from pipeline.errors import OneLineError


class JobError(OneLineError):
    """Base of every failure of the main job."""


class RunInputError(JobError):
    """Inputs of ``swaylab run`` that cannot be used together (logs of different robots,
    missing sample logs, a walk with no steps)."""


class SampleLogsNotFoundError(RunInputError):
    """The shipped sample logs cannot be found beside the installed swaylab."""


class IncompleteRunError(JobError):
    """One or more stages failed; the report was written and says what failed."""
