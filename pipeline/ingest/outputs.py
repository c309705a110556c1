"""The files ``ingest`` writes for one output path (light: no numpy, pandas or pyarrow).

In: the output path a user gives (``-o OUT``). Out: its table format (by extension) and every
file the export will create: the table itself and, for CSV only, the JSON sidecar
``OUT.csv.meta.json`` (metadata and Range series, which CSV cannot hold), and
:func:`check_outputs`, which checks all of them before any work starts with the shared policy
of :mod:`pipeline.fileio.outputs` (two output kinds of ingest's own are registered there).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from pipeline.errors import OutputError
from pipeline.fileio.outputs import check_output_file, register_kind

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


TABLE_KINDS: dict[str, str] = {"parquet": "parquet", "csv": "telemetry-csv", "npz": "npz"}
"""Table format -> output kind of :mod:`pipeline.fileio.outputs` (what ``--overwrite`` may
replace: a Parquet file, a CSV that starts with ingest's header, a zip/NPZ file)."""

SIDECAR_KIND = "telemetry-meta"
"""Output kind of the CSV sidecar: a JSON object whose first key is ``metadata``."""

CSV_HEADER = b"t,stamp_ns,"
"""How every CSV ingest writes begins."""


def _head(path: Path, n: int) -> bytes:
    """The first ``n`` bytes of ``path`` (b"" when it cannot be read)."""
    try:
        with path.open("rb") as f:
            return f.read(n)
    except OSError:
        return b""


def _sniff_csv(path: Path) -> bool:
    return _head(path, len(CSV_HEADER)) == CSV_HEADER


def _sniff_sidecar(path: Path) -> bool:
    head = _head(path, 64)
    return head.startswith(b"{") and head[1:].lstrip().startswith(b'"metadata"')


register_kind("telemetry-csv", _sniff_csv)
register_kind(SIDECAR_KIND, _sniff_sidecar)


def check_outputs(path: Path, *, inputs: Iterable[Path], overwrite: bool) -> list[Path]:
    """Check every file an export to ``path`` writes, before any work; return them.

    :func:`pipeline.fileio.outputs.check_output_file` for the table and the CSV sidecar:
    refused (:class:`~pipeline.ingest.errors.ExportError`) are an unknown extension, an
    output that is one of ``inputs`` (the log, the mapping files) or lies inside a log
    directory, a missing or non-directory parent, a name too long, an existing file without
    ``overwrite``, and, even with ``overwrite``, anything that is not a previous output of
    the same kind (a directory, a file of another content).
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
            check_output_file(out, kind=kind, overwrite=overwrite, inputs=srcs)
        except OutputError as err:
            raise ExportError(str(err), path=out) from err
    return output_files(path)
