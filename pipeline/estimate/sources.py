"""Where the windowed estimate reads its rows from, and where it writes them.

In: a log's telemetry, either in memory (:class:`~pipeline.ingest.telemetry.Telemetry`) or in
the Parquet file the streaming ingest writes (:func:`pipeline.ingest.stream.stream_to_file`).
Out: row ranges of it as :class:`Telemetry` windows and (k, J) effort blocks in the robot's
joint order (:class:`TelemetryRows`, :class:`TelemetryInMemory`, :class:`TelemetryFile`),
and ``.npy`` files written block by block (:class:`NpyAppender`) and read back by rows
(:func:`read_rows`, plain reads: memory-mapped pages would stay resident for the rest of the
run).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, BinaryIO, Protocol

import numpy as np

from pipeline.ingest.telemetry import IngestMetadata, Telemetry


class TelemetryRows(Protocol):
    """N joint-state rows: ``t`` (N,) s, ``stamp_ns`` (N,) int64 ns, ``metadata`` the ingest's
    metadata; rows [a, b) as Telemetry or as the (b - a, J) effort in ``joint_names`` order."""

    t: np.ndarray
    stamp_ns: np.ndarray
    metadata: IngestMetadata

    def __len__(self) -> int:
        """N."""
        ...

    def telemetry(self, a: int, b: int) -> Telemetry:
        """Rows [a, b) as Telemetry (no Range series)."""
        ...

    def effort(self, a: int, b: int, joint_names: tuple[str, ...]) -> np.ndarray:
        """(b - a, J) logged effort, N m, columns in ``joint_names`` order."""
        ...


def _columns(have: tuple[str, ...], want: tuple[str, ...]) -> np.ndarray:
    where = {name: i for i, name in enumerate(have)}
    return np.array([where[n] for n in want])


class TelemetryInMemory:
    """:class:`TelemetryRows` of a Telemetry already in memory (views, no copies)."""

    def __init__(self, tel: Telemetry) -> None:
        self.tel = tel
        self.t = np.asarray(tel.t, dtype=float)
        self.stamp_ns = np.asarray(tel.stamp_ns)
        self.metadata = tel.metadata

    def __len__(self) -> int:
        """N."""
        return len(self.t)

    def telemetry(self, a: int, b: int) -> Telemetry:
        """Rows [a, b) (no Range series)."""
        x = self.tel
        return Telemetry(t=x.t[a:b], stamp_ns=x.stamp_ns[a:b], joint_names=x.joint_names,
                         q=x.q[a:b], qd=x.qd[a:b], effort=x.effort[a:b],
                         imu_quat_xyzw=x.imu_quat_xyzw[a:b], gyro=x.gyro[a:b],
                         accel=x.accel[a:b], corner_heights={}, tire_compressions={},
                         metadata=x.metadata)

    def effort(self, a: int, b: int, joint_names: tuple[str, ...]) -> np.ndarray:
        """(b - a, J) effort in ``joint_names`` order."""
        cols = _columns(tuple(self.tel.joint_names), joint_names)
        return np.asarray(self.tel.effort[a:b], dtype=float)[:, cols]


class TelemetryFile:
    """:class:`TelemetryRows` of the streaming ingest's Parquet file (columns ``t``,
    ``stamp_ns``, ``q.NAME``, ``qd.NAME``, ``effort.NAME``, ``imu.*``, ``gyro.*``,
    ``accel.*``), read row group by row group."""

    def __init__(self, path: Path, names: tuple[str, ...], metadata: IngestMetadata) -> None:
        import pyarrow.parquet as pq

        self.pf = pq.ParquetFile(path)
        self.names, self.metadata = names, metadata
        both = self.pf.read(columns=["t", "stamp_ns"])
        self.t = both.column("t").to_numpy()
        self.stamp_ns = both.column("stamp_ns").to_numpy()
        sizes = [self.pf.metadata.row_group(i).num_rows for i in range(self.pf.num_row_groups)]
        self.starts = np.r_[0, np.cumsum(sizes)]

    def __len__(self) -> int:
        """N."""
        return len(self.t)

    def read(self, a: int, b: int, columns: list[str] | None = None) -> dict[str, np.ndarray]:
        """Columns of rows [a, b)."""
        g0 = int(np.searchsorted(self.starts, a, "right") - 1)
        g1 = int(np.searchsorted(self.starts, b, "left"))
        table = self.pf.read_row_groups(list(range(g0, g1)), columns=columns)
        off = int(self.starts[g0])
        return {name: table.column(name).to_numpy()[a - off:b - off]
                for name in table.column_names}

    def telemetry(self, a: int, b: int) -> Telemetry:
        """Rows [a, b) as Telemetry (no Range series)."""
        c = self.read(a, b)

        def block(prefix: str, keys: tuple[str, ...]) -> np.ndarray:
            cols = [c[f"{prefix}.{k}"] for k in keys]  # float64 columns: stacked, one copy
            return np.stack(cols, axis=1).astype(float, copy=False)

        return Telemetry(t=c["t"], stamp_ns=c["stamp_ns"], joint_names=self.names,
                         q=block("q", self.names), qd=block("qd", self.names),
                         effort=block("effort", self.names),
                         imu_quat_xyzw=block("imu", ("qx", "qy", "qz", "qw")),
                         gyro=block("gyro", ("x", "y", "z")),
                         accel=block("accel", ("x", "y", "z")), corner_heights={},
                         tire_compressions={}, metadata=self.metadata)

    def effort(self, a: int, b: int, joint_names: tuple[str, ...]) -> np.ndarray:
        """(b - a, J) effort in ``joint_names`` order."""
        cols = [f"effort.{name}" for name in joint_names]
        eff = self.read(a, b, cols)
        return np.stack([eff[c] for c in cols], axis=1).astype(float, copy=False)


class NpyAppender:
    """A ``.npy`` file of a known final shape, written row block by row block."""

    def __init__(self, path: Path, shape: tuple[int, ...], dtype: np.dtype[Any]) -> None:
        self.path, self.shape, self.dtype = path, shape, np.dtype(dtype)
        self.fh: BinaryIO = path.open("wb")
        header = {"descr": np.lib.format.dtype_to_descr(self.dtype), "fortran_order": False,
                  "shape": shape}
        np.lib.format.write_array_header_2_0(self.fh, header)
        self.rows = 0

    def append(self, block: np.ndarray) -> None:
        """Append (k, ...) rows."""
        self.fh.write(np.ascontiguousarray(block, dtype=self.dtype).tobytes())
        self.rows += len(block)

    def close(self) -> None:
        """Close; the file must be complete."""
        self.fh.close()
        if self.rows != self.shape[0]:
            raise RuntimeError(f"{self.path}: {self.rows} rows written, {self.shape[0]} expected")


def read_rows(path: Path, a: int, b: int) -> np.ndarray:
    """Rows [a, b) of a C-order ``.npy`` file, read (not memory-mapped: mapped pages would
    count as resident memory for the rest of the run)."""
    with path.open("rb") as fh:
        version = np.lib.format.read_magic(fh)
        read = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                else np.lib.format.read_array_header_2_0)
        shape, fortran, dtype = read(fh)
        if fortran:
            raise RuntimeError(f"{path}: Fortran-ordered arrays are not written here")
        row = int(np.prod(shape[1:], dtype=np.int64))
        fh.seek(fh.tell() + a * row * dtype.itemsize)
        data = np.fromfile(fh, dtype=dtype, count=(b - a) * row)
    return data.reshape((b - a, *shape[1:]))
