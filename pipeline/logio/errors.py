"""Errors of :mod:`pipeline.logio` (writing field logs).

One base per direction: :class:`LogWriteError` for a log that cannot be written,
:class:`StreamValueError` for sensor streams that are malformed before any byte is written.
Messages name the path or field and say what to do.
"""

from __future__ import annotations

from pipeline.errors import InputValueError, OutputError, UsageError


class LogWriteError(OutputError):
    """A log file or bag directory that cannot be written."""


class LogExistsError(LogWriteError):
    """The output path exists and ``overwrite`` was not given."""


class LogFormatError(LogWriteError, UsageError):
    """An unknown log format, compression or topic key (a usage error, exit code 2)."""


class StreamValueError(InputValueError):
    """Sensor streams with wrong shapes, lengths, dtypes or non-finite stamps."""
