"""The files ``ingest`` writes for one output path (light: no numpy, pandas or pyarrow).

In: the output path a user gives (``-o OUT``). Out: its table format (by extension) and every
file the export will create: the table itself and, for CSV only, the JSON sidecar
``OUT.csv.meta.json`` (metadata and Range series, which CSV cannot hold), and
:func:`check_outputs`, which checks all of them before any work starts with the shared policy
of :mod:`pipeline.fileio.outputs` (an earlier output is recognised by the :data:`TELEMETRY`
marker).
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

from pipeline.errors import OutputError
from pipeline.fileio.markers import MARKER_KEY
from pipeline.fileio.outputs import check_output_file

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


TELEMETRY = "telemetry"
"""The marker every ingest output carries (:mod:`pipeline.fileio.markers`): the Parquet
key-value metadata, the NPZ entry, the CSV sidecar's key. The CSV itself carries none (a
spreadsheet would show it as a row): its sidecar names it with its size and modification time."""

TABLE_KINDS: dict[str, str] = {"parquet": "parquet", "csv": "csv", "npz": "npz"}
"""Table format -> output kind of :mod:`pipeline.fileio.outputs`."""

SIDECAR_KIND = "json"
"""Output kind of the CSV sidecar."""


def csv_identity(path: Path, name: str) -> dict[str, object]:
    """What the sidecar records of the finished CSV ``path`` (to be renamed to ``name``): its
    name, size and modification time, which the rename keeps."""
    st = path.stat()
    return {"name": name, "bytes": st.st_size, "mtime_ns": st.st_mtime_ns}


def csv_is_earlier(path: Path) -> bool:
    """True when ``path`` is the CSV of an earlier ingest: its sidecar carries the marker and
    names it with its present size and modification time (an edited or replaced CSV is not)."""
    try:
        side = json.loads(csv_sidecar(path).read_text(encoding="utf-8"))
        return (isinstance(side, dict) and side.get(MARKER_KEY) == TELEMETRY
                and side.get("table") == csv_identity(path, path.name))
    except (OSError, ValueError):
        return False


def check_outputs(path: Path, *, inputs: Iterable[Path], overwrite: bool) -> list[Path]:
    """Check every file an export to ``path`` writes, before any work; return them.

    :func:`pipeline.fileio.outputs.check_output_file` for the table and the CSV sidecar:
    refused (:class:`~pipeline.ingest.errors.ExportError`) are an unknown extension, an
    output that is one of ``inputs`` (the log, the mapping files) or lies inside a log
    directory, a missing or non-directory parent, a name too long, an existing file without
    ``overwrite``, and, even with ``overwrite``, anything that is not an earlier ingest output
    (a directory, a file without the :data:`TELEMETRY` marker).
    """
    from pipeline.ingest.errors import ExportError

    fmt = table_format(path)
    if fmt is None:
        raise ExportError(f"{path}: unknown output extension {path.suffix or '(none)'}; use "
                          f"one of {', '.join(EXTENSIONS)}", path=path)
    kinds = [TABLE_KINDS[fmt]] + ([SIDECAR_KIND] if fmt == "csv" else [])
    srcs = list(inputs)
    for out, kind in zip(output_files(path), kinds, strict=True):
        try:
            check_output_file(out, kind=kind, what=TELEMETRY, overwrite=overwrite, inputs=srcs,
                              earlier=csv_is_earlier if kind == "csv" else None)
        except OutputError as err:
            raise ExportError(str(err), path=out) from err
    return output_files(path)
