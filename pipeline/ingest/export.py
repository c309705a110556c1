"""Write a :class:`Telemetry` to Parquet, CSV or NPZ, chosen by the output's extension.

In: a Telemetry and an output path. Out: that one file (plus, for CSV only, a JSON sidecar
``OUT.meta.json`` beside it holding the metadata and Range series, which CSV cannot).

Table layout (one row per joint-state sample): ``t`` (s), ``stamp_ns``, ``q.<joint>`` (rad),
``qd.<joint>`` (rad/s), ``effort.<joint>`` (N·m), ``imu.qx qy qz qw``, ``gyro.x y z`` (rad/s),
``accel.x y z`` (m/s²). Parquet stores the metadata and Range series as JSON in the schema
metadata (keys ``swaylab.metadata``, ``swaylab.ranges``); NPZ stores arrays by name
(``q``, ``qd``, ... ``corner_<k>_t``, ``corner_<k>_range_m``, ``metadata_json``), no pickles.

Writes are atomic (temporary file in the same directory, then rename) and confined: nothing is
written outside the output's directory, an existing file is refused unless ``overwrite``.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.ingest.errors import ExportError, brief
from pipeline.ingest.telemetry import Telemetry

EXTENSIONS = (".parquet", ".csv", ".npz")


def telemetry_frame(tel: Telemetry) -> pd.DataFrame:
    """The per-sample table described in the module docstring."""
    cols: dict[str, Any] = {"t": tel.t, "stamp_ns": tel.stamp_ns}
    for prefix, arr in (("q", tel.q), ("qd", tel.qd), ("effort", tel.effort)):
        for j, name in enumerate(tel.joint_names):
            cols[f"{prefix}.{name}"] = arr[:, j]
    for k, axis in enumerate(("qx", "qy", "qz", "qw")):
        cols[f"imu.{axis}"] = tel.imu_quat_xyzw[:, k]
    for k, axis in enumerate("xyz"):
        cols[f"gyro.{axis}"] = tel.gyro[:, k]
        cols[f"accel.{axis}"] = tel.accel[:, k]
    return pd.DataFrame(cols)


def ranges_dict(tel: Telemetry) -> dict[str, Any]:
    """Range series as JSON-ready lists: {"corner_heights": {k: {frame_id, t, range_m}}, ...}."""
    return {
        kind: {str(k): {"frame_id": s.frame_id, "t": s.t.tolist(), "range_m": s.range_m.tolist()}
               for k, s in series.items()}
        for kind, series in (("corner_heights", tel.corner_heights),
                             ("tire_compressions", tel.tire_compressions))
    }


def _atomic(path: Path, overwrite: bool, write: Callable[[Path], None]) -> None:
    if path.exists() and not overwrite:
        raise ExportError(f"{path} exists; pass --overwrite or choose another output",
                          path=path)
    if path.is_dir():
        raise ExportError(f"{path} is a directory; give a file name ending in {EXTENSIONS}",
                          path=path)
    parent = path.parent
    if not parent.is_dir():
        raise ExportError(f"{path}: directory {parent} does not exist; create it first",
                          path=path)
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=parent)
    except OSError as err:
        raise ExportError(f"{path}: cannot write in {parent} ({err.strerror})",
                          path=path) from err
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as err:
        raise ExportError(f"{path}: writing failed ({brief(err)})", path=path) from err
    finally:
        tmp.unlink(missing_ok=True)


def write_telemetry(tel: Telemetry, out: str | Path, *, overwrite: bool = False) -> list[Path]:
    """Write ``tel`` to ``out`` by extension; return the files written.

    Raises:
        ExportError: unknown extension, existing output, missing directory, write failure.
    """
    path = Path(out)
    ext = path.suffix.lower()
    if ext not in EXTENSIONS:
        raise ExportError(f"{path}: unknown output extension {ext or '(none)'}; use one of "
                          f"{', '.join(EXTENSIONS)}", path=path)
    meta_json = json.dumps(tel.metadata.to_dict(), sort_keys=True)
    ranges_json = json.dumps(ranges_dict(tel), sort_keys=True)
    if ext == ".parquet":
        table = pa.Table.from_pandas(telemetry_frame(tel), preserve_index=False)
        table = table.replace_schema_metadata({
            **(table.schema.metadata or {}),
            b"swaylab.metadata": meta_json.encode(), b"swaylab.ranges": ranges_json.encode()})
        _atomic(path, overwrite, lambda tmp: pq.write_table(table, tmp, compression="zstd"))
        return [path]
    if ext == ".csv":
        side = path.with_name(path.name + ".meta.json")
        frame = telemetry_frame(tel)
        _atomic(path, overwrite, lambda tmp: frame.to_csv(tmp, index=False, float_format="%.17g"))
        body = json.dumps({"metadata": json.loads(meta_json), "ranges": json.loads(ranges_json)},
                          indent=1, sort_keys=True)
        def write_side(tmp: Path) -> None:
            tmp.write_text(body, encoding="utf-8")

        _atomic(side, True, write_side)
        return [path, side]
    arrays: dict[str, np.ndarray] = {
        "t": tel.t, "stamp_ns": tel.stamp_ns, "joint_names": np.array(tel.joint_names),
        "q": tel.q, "qd": tel.qd, "effort": tel.effort, "imu_quat_xyzw": tel.imu_quat_xyzw,
        "gyro": tel.gyro, "accel": tel.accel, "metadata_json": np.array(meta_json)}
    for kind, series in (("corner", tel.corner_heights), ("tire", tel.tire_compressions)):
        for k, s in series.items():
            arrays[f"{kind}_{k}_t"] = s.t
            arrays[f"{kind}_{k}_range_m"] = s.range_m

    def write_npz(tmp: Path) -> None:
        with tmp.open("wb") as f:
            np.savez_compressed(f, allow_pickle=False, **arrays)

    _atomic(path, overwrite, write_npz)
    return [path]
