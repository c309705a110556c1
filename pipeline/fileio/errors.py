"""Errors of :mod:`pipeline.fileio`: files shared between stages that cannot be read."""

from __future__ import annotations

from pipeline.errors import SpringsError


class SpringsFileError(SpringsError):
    """A springs file that cannot be read: missing, not TOML/JSON, a leg or key missing or bad."""
