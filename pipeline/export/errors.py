"""Errors of :mod:`pipeline.export`: every deliberate failure is an :class:`ExportError`.

Reading the log and estimating raise the ingest and estimate stages' own errors; these are the
export's: an output that cannot be written.
"""

from __future__ import annotations

from pipeline.errors import OutputError, SwaylabError


class ExportError(SwaylabError):
    """Base of every export failure."""


class ExportWriteError(ExportError, OutputError):
    """The MCAP output cannot be written."""
