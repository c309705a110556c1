"""Errors of :mod:`pipeline.fileio`: files shared between stages that cannot be read, inputs
that are not files."""

from __future__ import annotations

from pipeline.errors import SpringsError, SwaylabError


class SpringsFileError(SpringsError):
    """A springs file that cannot be read: missing, not TOML/JSON, a leg or key missing or bad."""


class SpringsLegCountError(SpringsFileError):
    """A springs file made for a robot with another number of legs than the robot in use."""


class InputFileError(SwaylabError):
    """An input path that is not a regular file or directory (a FIFO, a device, a socket)."""
