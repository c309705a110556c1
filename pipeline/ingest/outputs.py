"""The files ``ingest`` writes for one output path (light: no numpy, pandas or pyarrow).

In: the output path a user gives (``-o OUT``). Out: its table format (by extension) and every
file the export will create: the table itself and, for CSV only, the JSON sidecar
``OUT.csv.meta.json`` (metadata and Range series, which CSV cannot hold). The command line
checks all of them before any work starts.
"""

from __future__ import annotations

import os
from pathlib import Path

EXTENSIONS: tuple[str, ...] = (".parquet", ".csv", ".npz")
"""Table formats, chosen by the output's extension (case-insensitive)."""

SIDECAR_SUFFIX = ".meta.json"
"""Appended to a CSV output's name for its metadata sidecar."""


def table_format(path: Path) -> str | None:
    """``parquet``, ``csv`` or ``npz`` for an output path by its extension; None otherwise."""
    ext = path.suffix.lower()
    return ext[1:] if ext in EXTENSIONS else None


def csv_sidecar(path: Path) -> Path:
    """``OUT.csv.meta.json`` beside the CSV output ``path``."""
    return path.with_name(path.name + SIDECAR_SUFFIX)


def output_files(path: Path) -> list[Path]:
    """Every file an export to ``path`` writes: the table, plus the sidecar for CSV."""
    return [path, csv_sidecar(path)] if table_format(path) == "csv" else [path]


def real_path(path: Path) -> Path:
    """``path`` with symbolic links resolved as far as they go (a loop stays unresolved)."""
    try:
        return path.resolve()
    except (OSError, RuntimeError):
        return Path(os.path.abspath(path))


def check_outputs(path: Path, *, log: Path, overwrite: bool) -> list[Path]:
    """Check every file an export to ``path`` writes, before any work; return them.

    Refused (:class:`~pipeline.ingest.errors.ExportError`): an output that is the log or lies
    inside a log directory, an existing file without ``overwrite``, a directory, a missing
    parent directory.
    """
    from pipeline.ingest.errors import ExportError

    log_real = real_path(log)
    for out in output_files(path):
        real = real_path(out)
        if real == log_real or log_real in real.parents:
            raise ExportError(f"-o {out}: that is the input log {log}; choose another output",
                              path=out)
        if out.is_dir():
            raise ExportError(f"-o {out} is a directory; give a file name ending in "
                              f"{', '.join(EXTENSIONS)}", path=out)
        if out.exists() and not overwrite:
            raise ExportError(f"{out} exists; pass --overwrite or choose another output",
                              path=out)
        if not out.parent.is_dir():
            raise ExportError(f"{out}: directory {out.parent} does not exist; create it first",
                              path=out)
    return output_files(path)
