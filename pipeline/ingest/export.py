"""Write a :class:`Telemetry` to Parquet, CSV or NPZ, chosen by the output's extension.

In: a Telemetry and an output path. Out: that one file (plus, for CSV only, a JSON sidecar
``OUT.csv.meta.json`` beside it holding the metadata and Range series, which CSV cannot).

Table layout (one row per joint-state sample): ``t`` (s), ``stamp_ns``, ``q.<joint>`` (rad),
``qd.<joint>`` (rad/s), ``effort.<joint>`` (N·m), ``imu.qx qy qz qw``, ``gyro.x y z`` (rad/s),
``accel.x y z`` (m/s²). Parquet stores the metadata and Range series as JSON in the schema
metadata (keys ``swaylab.metadata``, ``swaylab.ranges``); NPZ stores arrays by name
(``q``, ``qd``, ... ``corner_<k>_t``, ``corner_<k>_range_m``, ``metadata_json``), no pickles, stored
uncompressed (``np.savez``: deflating 100+ float64 columns costs seconds and saves little on
noisy sensor data; use Parquet for compact files). Parquet tables are built with pyarrow
directly; pandas is imported only for CSV. Each file carries swaylab's output marker
(Parquet key ``swaylab_output``, NPZ entry ``swaylab_output``, the CSV sidecar's key
``swaylab_output`` with the CSV's size and modification time), by which ``--overwrite`` knows
an earlier output (:mod:`pipeline.fileio.markers`).

Writes are atomic (temporary file in the same directory, then rename, with the mode the umask
gives; removed on failure and on SIGTERM) and checked first: nothing is written outside the
output's directory, an input is never replaced, an existing file only with ``overwrite`` and
only when it is an earlier ingest output, by its marker (:mod:`pipeline.ingest.outputs`).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pipeline.fileio.markers import MARKER_KEY, json_marker, npz_marker, parquet_marker
from pipeline.fileio.outputs import atomic_file
from pipeline.ingest.outputs import EXTENSIONS, TELEMETRY, check_outputs, csv_identity
from pipeline.ingest.telemetry import RangeSeries, Telemetry

if TYPE_CHECKING:
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

__all__ = ["EXTENSIONS", "ChunkWriter", "ranges_dict", "series_dict", "sidecar_text",
           "telemetry_columns", "telemetry_frame", "telemetry_table", "write_telemetry"]


PARQUET_OPTIONS: dict[str, Any] = {"compression": "zstd", "use_dictionary": False,
                                   "use_byte_stream_split": True}
"""Parquet writer options: zstd over byte-stream-split columns (the float64 bytes regrouped by
significance, which zstd compresses ~20 % smaller), no dictionary pages (sensor readings
rarely repeat: dictionaries made the files larger and the writes 4x slower)."""
WORK_PARQUET_OPTIONS: dict[str, Any] = {"compression": "none", "use_dictionary": False,
                                        "write_statistics": False}
"""Options of a work file read back once and removed (a windowed estimate's ingest): plain
pages without statistics (it is read by row group), nothing to compress or decode (zstd
took half of a 1-hour walk's ingest), about
8 bytes per value on disk (about 0.35 GB per hour at 100 Hz for 36 joints)."""


def telemetry_frame(tel: Telemetry) -> pd.DataFrame:
    """The per-sample table described in the module docstring, as a pandas DataFrame."""
    import pandas as pd

    return pd.DataFrame(telemetry_columns(tel))


def telemetry_table(tel: Telemetry, schema: pa.Schema | None = None) -> pa.Table:
    """The per-sample table as a pyarrow Table (columns as in the module docstring).

    Each column is handed to Arrow as a contiguous buffer (``Array.from_buffers``): pyarrow's
    converters from numpy look for pandas objects and import pandas (~0.3 s) on first use.
    NaN stays NaN (no nulls). ``schema``: the schema of the table (a chunk of a stream).
    """
    import pyarrow as pa

    types = {np.dtype(np.float64): pa.float64(), np.dtype(np.int64): pa.int64()}
    names, arrays = [], []
    for name, col in telemetry_columns(tel).items():
        arr = np.ascontiguousarray(col)
        names.append(name)
        arrays.append(pa.Array.from_buffers(types[arr.dtype], arr.size,
                                            [None, pa.py_buffer(arr)]))
    if schema is not None:
        return pa.Table.from_arrays(arrays, schema=schema)
    return pa.Table.from_arrays(arrays, names=names)


def telemetry_columns(tel: Telemetry) -> dict[str, Any]:
    """Column name -> (N,) array of the per-sample table (views into ``tel``)."""
    cols: dict[str, Any] = {"t": tel.t, "stamp_ns": tel.stamp_ns}
    for prefix, arr in (("q", tel.q), ("qd", tel.qd), ("effort", tel.effort)):
        for j, name in enumerate(tel.joint_names):
            cols[f"{prefix}.{name}"] = arr[:, j]
    for k, axis in enumerate(("qx", "qy", "qz", "qw")):
        cols[f"imu.{axis}"] = tel.imu_quat_xyzw[:, k]
    for k, axis in enumerate("xyz"):
        cols[f"gyro.{axis}"] = tel.gyro[:, k]
        cols[f"accel.{axis}"] = tel.accel[:, k]
    return cols


def ranges_dict(tel: Telemetry) -> dict[str, Any]:
    """Range series as JSON-ready lists: {"corner_heights": {k: {frame_id, t, range_m}}, ...}."""
    return series_dict(tel.corner_heights, tel.tire_compressions)


def series_dict(corners: dict[int, RangeSeries], tires: dict[int, RangeSeries]
                ) -> dict[str, Any]:
    """:func:`ranges_dict` from the two Range-series dicts."""
    return {
        kind: {str(k): {"frame_id": s.frame_id, "t": s.t.tolist(), "range_m": s.range_m.tolist()}
               for k, s in series.items()}
        for kind, series in (("corner_heights", corners), ("tire_compressions", tires))
    }


def sidecar_text(meta_json: str, ranges_json: str, table: dict[str, object]) -> str:
    """The CSV sidecar's JSON: ``{"metadata": ..., "ranges": ..., "swaylab_output":
    "telemetry", "table": {name, bytes, mtime_ns}}`` (sorted keys; ``table``: the finished
    CSV, :func:`~pipeline.ingest.outputs.csv_identity`, by which ``--overwrite`` knows it)."""
    return json.dumps({"metadata": json.loads(meta_json), "ranges": json.loads(ranges_json),
                       **json_marker(TELEMETRY), "table": table}, indent=1, sort_keys=True)


def write_telemetry(tel: Telemetry, out: str | Path, *, overwrite: bool = False,
                    inputs: Sequence[Path] = ()) -> list[Path]:
    """Write ``tel`` to ``out`` by extension; return the files written.

    Every file (the CSV sidecar too) is checked first (:func:`~pipeline.ingest.outputs.
    check_outputs`; the log ``tel.metadata.source`` and ``inputs`` are never replaced), then
    written under a temporary name and renamed (:func:`pipeline.fileio.outputs.atomic_file`).

    Raises:
        ExportError: unknown extension, existing output, missing directory, an input.
        OutputError: the write itself failed (nothing is left behind).
    """
    path = Path(out)
    files = check_outputs(path, inputs=[Path(tel.metadata.source), *inputs],
                          overwrite=overwrite)
    ext = path.suffix.lower()
    meta_json = json.dumps(tel.metadata.to_dict(), sort_keys=True)
    ranges_json = json.dumps(ranges_dict(tel), sort_keys=True)
    if ext == ".parquet":
        import pyarrow.parquet as pq

        table = telemetry_table(tel)
        table = table.replace_schema_metadata({
            **(table.schema.metadata or {}),
            b"swaylab.metadata": meta_json.encode(), b"swaylab.ranges": ranges_json.encode(),
            **parquet_marker(TELEMETRY)})
        with atomic_file(path) as tmp:
            pq.write_table(table, tmp, **PARQUET_OPTIONS)
        return files
    if ext == ".csv":
        frame = telemetry_frame(tel)
        with atomic_file(files[1]) as side, atomic_file(path) as tmp:  # CSV renamed first
            frame.to_csv(tmp, index=False, float_format="%.17g")
            side.write_text(sidecar_text(meta_json, ranges_json, csv_identity(tmp, path.name)),
                            encoding="utf-8")
        return files
    arrays: dict[str, np.ndarray] = {
        "t": tel.t, "stamp_ns": tel.stamp_ns, "joint_names": np.array(tel.joint_names),
        "q": tel.q, "qd": tel.qd, "effort": tel.effort, "imu_quat_xyzw": tel.imu_quat_xyzw,
        "gyro": tel.gyro, "accel": tel.accel, "metadata_json": np.array(meta_json),
        **npz_marker(TELEMETRY)}
    for kind, series in (("corner", tel.corner_heights), ("tire", tel.tire_compressions)):
        for k, s in series.items():
            arrays[f"{kind}_{k}_t"] = s.t
            arrays[f"{kind}_{k}_range_m"] = s.range_m
    with atomic_file(path) as tmp, tmp.open("wb") as f:
        np.savez(f, allow_pickle=False, **arrays)
    return files


class ChunkWriter:
    """Appends :class:`Telemetry` chunks to one Parquet or CSV file.

    Parquet: one row group per chunk, or per run of consecutive chunks of at least
    ``min_rows`` rows (the writer keeps ~2 KB of footer metadata per column and row group in
    memory until it closes, so the caller bounds the number of row groups).
    ``close(meta_json, ranges_json)`` finishes the file: Parquet gets the two footer keys of
    :func:`write_telemetry`; for CSV they go to the sidecar (see :func:`write_csv_sidecar`).
    ``abort()`` closes the handles without finishing (the caller removes the file).
    ``options``: the Parquet writer's (default :data:`PARQUET_OPTIONS`).
    """

    def __init__(self, path: Path, ext: str, min_rows: int = 0,
                 options: dict[str, Any] | None = None) -> None:
        self.path, self.ext, self.min_rows = path, ext, min_rows
        self.options = PARQUET_OPTIONS if options is None else options
        self.parquet: pq.ParquetWriter | None = None  # created with the first chunk
        self.schema: pa.Schema | None = None
        self.csv = path.open("w", encoding="utf-8", newline="") if ext == ".csv" else None
        self.rows = 0
        self.pending: list[pa.Table] = []

    def __call__(self, tel: Telemetry) -> None:
        if self.csv is not None:
            telemetry_frame(tel).to_csv(self.csv, index=False, header=self.rows == 0,
                                        float_format="%.17g")
        else:
            import pyarrow.parquet as pq

            table = telemetry_table(tel, self.schema)  # the first chunk fixes the schema
            if self.parquet is None:
                self.schema = table.schema
                # without the Arrow schema blob the footer keys (added at close) are the
                # schema metadata readers see, as in write_telemetry
                self.parquet = pq.ParquetWriter(self.path, self.schema, **self.options,
                                                store_schema=False)
            self.pending.append(table)
            if sum(t.num_rows for t in self.pending) >= self.min_rows:
                self._flush()
        self.rows += len(tel)

    def _flush(self) -> None:
        if self.pending and self.parquet is not None:
            import pyarrow as pa

            table = pa.concat_tables(self.pending)
            self.pending = []
            self.parquet.write_table(table, row_group_size=max(table.num_rows, 1))

    def close(self, meta_json: str, ranges_json: str) -> None:
        """Finish the file."""
        if self.csv is not None:
            self.csv.close()
        elif self.parquet is not None:
            self._flush()
            schema_meta = self.schema.metadata if self.schema is not None else None
            keys = {k.decode(): v.decode() for k, v in (schema_meta or {}).items()}
            self.parquet.add_key_value_metadata({**keys, "swaylab.metadata": meta_json,
                                                 "swaylab.ranges": ranges_json,
                                                 MARKER_KEY: TELEMETRY})
            self.parquet.close()

    def abort(self) -> None:
        """Close without finishing."""
        if self.csv is not None:
            self.csv.close()
        elif self.parquet is not None:
            self.parquet.close()
