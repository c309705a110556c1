"""The logs of a batch: LOG_OR_GLOB arguments -> a sorted, de-duplicated list of log paths.

In: command-line patterns (a log path, or a glob with ``*``, ``?``, ``[...]``; ``**`` recurses).
Out: :class:`BatchLog` entries, sorted by absolute path (the row order of the results table),
each with the name of its folder in the output directory.

A plain path is kept whatever file it is (a damaged or foreign file becomes an ``error`` row);
a named pipe or a device is refused at once (:func:`pipeline.fileio.inputs.check_input_path`:
reading it would never end). A glob
keeps only what looks like a log (MCAP magic, ROS 1 bag magic, a ROS 2 bag directory), so that
``logs/*`` skips truth sidecars and notes; a glob that keeps nothing is a :class:`NoLogsError`.
Folder names are the log's file name reduced to ``[A-Za-z0-9._-]`` (nothing can escape the
output directory); when two logs share a name, each gets 8 hex digits of its path's hash.
"""

from __future__ import annotations

import glob
import hashlib
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from pipeline.batch.errors import NoLogsError
from pipeline.fileio.inputs import check_input_path
from pipeline.ingest.errors import IngestError
from pipeline.ingest.formats import detect

_GLOB_CHARS = re.compile(r"[*?\[]")
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


@dataclass(frozen=True)
class BatchLog:
    """One log of the batch: ``path`` (absolute) and ``folder`` (its output folder name)."""

    path: Path
    folder: str


def looks_like_log(path: Path) -> bool:
    """True when ``path`` is a file or directory in a format ingest reads (by content)."""
    try:
        detect(path)
    except IngestError:
        return False
    return True


def _expand_one(pattern: str) -> list[Path]:
    if not _GLOB_CHARS.search(pattern):
        path = Path(pattern)
        if not (path.exists() or path.is_symlink()):
            raise NoLogsError(f"{pattern}: no such log file or directory; check the path")
        check_input_path(path, "log")  # a FIFO or a device would block the hash forever
        return [path]
    matches = sorted(Path(m) for m in glob.glob(pattern, recursive=True))
    logs = [m for m in matches if looks_like_log(m)]
    if not logs:
        what = (f"matches {len(matches)} path(s) but none is an MCAP file, ROS 1 bag or ROS 2 "
                "bag directory" if matches else "matches nothing")
        raise NoLogsError(f"glob {pattern!r} {what}; check the pattern (quote it so that the "
                          "shell does not expand it)")
    return logs


def folder_name(path: Path) -> str:
    """``path``'s file name made safe for a folder: ``[A-Za-z0-9._-]``, no leading dot."""
    name = _UNSAFE.sub("_", path.name).lstrip(".") or "log"
    return name[:80]


def path_digest(path: Path) -> str:
    """8 hex digits of the SHA-256 of the absolute path text (stable across runs)."""
    return hashlib.sha256(str(path).encode("utf-8", "surrogateescape")).hexdigest()[:8]


def expand_logs(patterns: Sequence[str]) -> list[BatchLog]:
    """Every log named by ``patterns``, sorted by absolute path, each once.

    Raises:
        NoLogsError: no pattern given, a path that does not exist, a glob that keeps nothing.
        InputFileError: a path that is a FIFO, a device or a socket.
    """
    if not patterns:
        raise NoLogsError("no log given; name log files, ROS 2 bag directories or globs")
    seen: dict[Path, None] = {}
    for pattern in patterns:
        for path in _expand_one(pattern):
            seen.setdefault(path.absolute(), None)
    paths = sorted(seen, key=str)
    names = [folder_name(p) for p in paths]
    clash = {n for n in names if names.count(n) > 1}
    return [BatchLog(p, f"{n}-{path_digest(p)}" if n in clash else n)
            for p, n in zip(paths, names, strict=True)]
