"""Errors of :mod:`pipeline.batch`: every deliberate failure is a :class:`BatchError`.

A failure of one log is never one of these: it becomes an ``error`` row of the results table.
These stop the whole batch before it starts (no log matched, the scheduler cannot be reached,
the output directory belongs to another batch). The CLI prints them as one line on stderr.
"""

from __future__ import annotations

from pipeline.errors import OutputError, SwaylabError


class BatchError(SwaylabError):
    """Base of every batch failure."""


class NoLogsError(BatchError):
    """A LOG_OR_GLOB argument that names no log (a glob matching nothing, a missing path)."""


class SchedulerError(BatchError):
    """The Dask scheduler given by ``--scheduler`` cannot be reached, or no worker joins it."""


class SettingsMismatchError(BatchError):
    """The output directory holds another batch's results made with other settings."""


class BatchOutputError(BatchError, OutputError):
    """The output directory cannot hold a batch (not a batch directory, unwritable)."""
