"""Input paths: every file a command reads is a regular file or a directory, checked at once.

In: a path a command will read (a log, a springs, rig, mapping or .msg file) and what it is for.
Out: nothing, or :class:`~pipeline.fileio.errors.InputFileError` naming what is there instead.

A named pipe or a device (``/dev/zero``) would block the reader or feed it forever; it is
refused before any work with what it is (the same words ``ingest`` uses for a log). A missing
path is left to the reader of that input (it knows what to suggest).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from pipeline.fileio.errors import InputFileError


def special_file_kind(mode: int) -> str | None:
    """What a ``stat`` mode is when it is neither a regular file nor a directory, else None."""
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):
        return None
    return ("a named pipe (FIFO)" if stat.S_ISFIFO(mode) else
            "a character device" if stat.S_ISCHR(mode) else
            "a block device" if stat.S_ISBLK(mode) else
            "a socket" if stat.S_ISSOCK(mode) else "not a regular file")


def check_input_path(path: str | os.PathLike[str], what: str = "input") -> None:
    """Refuse ``path`` when it exists and is not a regular file or directory (following links).

    Raises:
        InputFileError: a FIFO, a device or a socket, with ``what`` (``"--springs"``, ...).
    """
    p = Path(path)
    try:
        mode = p.stat().st_mode
    except OSError:
        return  # missing or unreadable: the input's own reader says so
    kind = special_file_kind(mode)
    if kind is not None:
        raise InputFileError(f"{what} {p}: {kind}, not a file; give a regular file (or a ROS 2 "
                             "bag directory for a log)")
