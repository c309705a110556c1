"""A log's folder in the batch output directory: written whole or not at all, and reused.

In: the folder path, the log's identity (absolute path, content hash, settings fingerprint),
its results row, its page and, for a successful log, a callback that writes the estimate files.
Out: ``DIR/logs/NAME/`` holding ``index.html`` (the page), ``row.json`` (the row), the estimate
files under ``estimate/`` and swaylab's output marker, built in a temporary sibling and swapped
in when complete (:class:`pipeline.fileio.outputs.OutputDir`). The marker records the identity
and the status; :func:`reusable_row` returns the row of a folder whose marker matches and whose
status is ``ok``, which is how a rerun skips finished logs. Error folders are always redone.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pipeline.batch.rows import OK, json_row, row_from_json
from pipeline.fileio.outputs import OutputDir, read_marker

LOG_COMMAND = "batch-log"
"""The ``command`` in the marker of a log folder."""
ROW_FILE = "row.json"
PAGE_FILE = "index.html"
ESTIMATE_DIR = "estimate"


def identity(log: str, content_hash: str, fingerprint: str) -> dict[str, str]:
    """What a finished folder must match to be reused."""
    return {"log": log, "content_hash": content_hash, "settings": fingerprint}


def write_folder(target: Path, ident: dict[str, str], row: dict[str, Any],
                 page: Callable[[list[str]], str],
                 contents: Callable[[Path], list[str]] | None = None) -> None:
    """Build the folder: ``contents(tmp_dir)`` writes files and returns their names relative to
    the folder; then the page (``page(files)``) and the row. Swapped in at the end.

    Raises:
        OutputError: the folder cannot be written (the caller reports the log as an error).
    """
    target.parent.mkdir(parents=True, exist_ok=True)
    with OutputDir(target, command=LOG_COMMAND, overwrite=True,
                   settings={**ident, "status": str(row["status"])}) as out:
        files = contents(out.path) if contents is not None else []
        out.file(PAGE_FILE).write_text(page(files), encoding="utf-8")
        out.file(ROW_FILE).write_text(json.dumps(json_row(row), indent=1, allow_nan=False)
                                      + "\n", encoding="utf-8")


def reusable_row(target: Path, ident: dict[str, str]) -> dict[str, Any] | None:
    """The row of a complete, successful earlier result for the same log content and settings,
    or None when the log has to be processed (again)."""
    marker = read_marker(target)
    if marker is None or marker.get("command") != LOG_COMMAND:
        return None
    if marker.get("settings") != {**ident, "status": OK}:
        return None
    try:
        data = json.loads((target / ROW_FILE).read_text(encoding="utf-8"))
        row = row_from_json(data)
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if row["status"] != OK or row["content_hash"] != ident["content_hash"]:
        return None
    return row


WORK_SUFFIX = ".estimate-work"


def work_dir(folder: Path) -> Path:
    """The scratch directory a worker estimates log folder ``folder`` in (beside it, hidden);
    removed when the log is done, left behind only by a worker that was killed."""
    return folder.with_name(f".{folder.name}{WORK_SUFFIX}")


def is_work_dir(path: Path) -> bool:
    """True for a worker's scratch directory (:func:`work_dir`)."""
    return (path.is_dir() and not path.is_symlink() and path.name.startswith(".")
            and path.name.endswith(WORK_SUFFIX))


def is_log_folder(path: Path) -> bool:
    """True when ``path`` is a folder this package wrote (its marker names the log command)."""
    marker = read_marker(path)
    return marker is not None and marker.get("command") == LOG_COMMAND
