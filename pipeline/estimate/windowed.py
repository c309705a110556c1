"""A log of any length -> the estimate files, window by window, in bounded memory.

In: a log path, a robot, the topic mapping, springs, payload, an output directory and a
window length. Out: the files of :mod:`pipeline.estimate.files` (``estimate.npz``,
``estimate.parquet``, ``moves.csv``, ``estimate.json``), equal in layout to
:func:`~pipeline.estimate.files.write_estimate` of one in-memory :func:`estimate`, and the
summary :class:`~pipeline.estimate.container.Estimate` (its big arrays memory-mapped).

How: the log is ingested straight to a temporary Parquet file in bounded memory
(:func:`pipeline.ingest.stream.stream_to_file`). Pass 1 reads it back in windows of
``window_s`` with ``MARGIN_S`` of context on both sides, estimates each (the odometry of a
window starts at the pose the previous window found for its first sample), keeps the core
rows, appends them to ``.npy`` files and feeds the torque-sensor statistics
(:class:`~pipeline.estimate.torque_sensors.SensorStats`); a move or step belongs to the
window in whose core it starts (the margin holds all of it). Pass 2, once the whole log's
bias is known, adds the measured torques and writes ``estimate.parquet`` row group by row
group. Memory: about one window's arrays (300 s at 100 Hz: 30k samples + margins).
Differences to one whole-log estimate: the IMU smoother and the still-period test run per
window (with margins), and the odometry is re-anchored at every window start.
"""

from __future__ import annotations

import itertools
import shutil
import zipfile
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.estimate.api import estimate
from pipeline.estimate.container import (
    Estimate,
    EstimatedFootfall,
    EstimatedMove,
    EstimatedSegment,
    EstimatedStep,
)
from pipeline.estimate.files import (
    ARRAYS,
    NPZ,
    PARQUET,
    PER_SAMPLE,
    sample_columns,
    write_summary_files,
)
from pipeline.estimate.moves import renumbered, with_measured_peaks
from pipeline.estimate.segments import renumber
from pipeline.estimate.torque_sensors import SensorStats
from pipeline.ingest.mapping import TopicMapping
from pipeline.ingest.telemetry import IngestMetadata, Telemetry
from pipeline.robot.model import Robot
from pipeline.statics.springs import Springs
from pipeline.statics.torques import critical_joint, torque_ratios

WINDOW_S = 300.0
MARGIN_S = 30.0
"""Context each side of a window's core, s (longer than any step: shift + lift + swing +
plant with holds)."""
MEASURED = ("tau_measured", "tau_ratio_measured", "max_tau_ratio_measured")
GLOBAL = ("effort_bias", "effort_bias_sigma", "initial_contacts_world_m")

ProgressFn = Callable[[int, int], None]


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


class TelemetryFile:
    """Rows of the streaming ingest's Parquet file as :class:`Telemetry` windows."""

    def __init__(self, path: Path, names: tuple[str, ...], meta: IngestMetadata) -> None:
        import pyarrow.parquet as pq

        self.pf = pq.ParquetFile(path)
        self.names, self.meta = names, meta
        self.t = self.pf.read(columns=["t"]).column(0).to_numpy()
        sizes = [self.pf.metadata.row_group(i).num_rows for i in range(self.pf.num_row_groups)]
        self.starts = np.r_[0, np.cumsum(sizes)]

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
            return np.stack([c[f"{prefix}.{k}"] for k in keys], axis=1).astype(float)

        return Telemetry(t=c["t"], stamp_ns=c["stamp_ns"], joint_names=self.names,
                         q=block("q", self.names), qd=block("qd", self.names),
                         effort=block("effort", self.names),
                         imu_quat_xyzw=block("imu", ("qx", "qy", "qz", "qw")),
                         gyro=block("gyro", ("x", "y", "z")),
                         accel=block("accel", ("x", "y", "z")), corner_heights={},
                         tire_compressions={}, metadata=self.meta)


def _windows(t: np.ndarray, window_s: float) -> list[tuple[int, int, int, int]]:
    """(read_a, core_a, core_b, read_b) row ranges covering all of ``t``."""
    n = len(t)
    edges = [0]
    while True:
        nxt = int(np.searchsorted(t, t[edges[-1]] + window_s, "left"))
        if nxt >= n or t[-1] - t[nxt] < 0.25 * window_s:
            break
        edges.append(nxt)
    edges.append(n)
    out = []
    for ca, cb in itertools.pairwise(edges):
        ra = int(np.searchsorted(t, t[ca] - MARGIN_S, "left"))
        rb = int(np.searchsorted(t, t[cb - 1] + MARGIN_S, "right"))
        out.append((ra, ca, cb, rb))
    return out


def estimate_log(log: Path, out_dir: Path, robot: Robot, *, mapping: TopicMapping | None = None,
                 springs: Springs | None = None, springs_source: str | None = None,
                 payload_kg: float = 0.0, payload_xyz_m: np.ndarray | None = None,
                 window_s: float = WINDOW_S, progress: ProgressFn | None = None,
                 ingest_progress: ProgressFn | None = None) -> Estimate:
    """Write the estimate files of ``log`` into the existing directory ``out_dir`` (module
    docstring); returns the summary Estimate (arrays memory-mapped from the work files,
    valid until ``out_dir`` is removed)."""
    from pipeline.ingest.stream import stream_to_file

    work = out_dir / ".work"
    work.mkdir()
    try:
        res = stream_to_file(log, work / "telemetry.parquet", mapping,
                             joint_names=robot.joint_names, progress=ingest_progress)
        src = TelemetryFile(work / "telemetry.parquet", robot.joint_names, res.metadata)
        est = _two_passes(src, work, out_dir, robot, springs, springs_source, payload_kg,
                          payload_xyz_m, window_s, progress)
    finally:
        for f in work.glob("*.parquet"):
            f.unlink()
    return est


def _two_passes(src: TelemetryFile, work: Path, out_dir: Path, robot: Robot,
                springs: Springs | None, springs_source: str | None, payload_kg: float,
                payload_xyz_m: np.ndarray | None, window_s: float,
                progress: ProgressFn | None) -> Estimate:
    import pyarrow as pa
    import pyarrow.parquet as pq

    t = src.t
    n = len(t)
    wins = _windows(t, window_s)
    stats = SensorStats(robot.n_joints)
    writers: dict[str, NpyAppender] = {}
    moves: list[EstimatedMove] = []
    steps: list[EstimatedStep] = []
    feet: list[EstimatedFootfall] = []
    segs: list[EstimatedSegment] = []
    warnings: list[str] = list(src.meta.warnings)
    start: tuple[float, float, float] | None = None
    first: Estimate | None = None
    drift: list[tuple[float, int]] = []
    for k, (ra, ca, cb, rb) in enumerate(wins):
        tel = src.telemetry(ra, rb)
        est = estimate(tel, robot, springs=springs, payload_kg=payload_kg,
                       payload_xyz_m=payload_xyz_m, springs_source=springs_source,
                       start_xy_yaw=start)
        first = first or est
        core = slice(ca - ra, cb - ra)
        for name in ARRAYS:
            if name in MEASURED or name in GLOBAL:
                continue
            arr = np.asarray(getattr(est, name))[core]
            if name not in writers:
                writers[name] = NpyAppender(work / f"{name}.npy", (n, *arr.shape[1:]), arr.dtype)
            writers[name].append(arr)
        stats.add(tel.effort[core], est.tau[core], est.still[core], est.valid[core])
        t_a, t_b = t[ca], t[cb - 1]
        moves += [m for m in est.moves if t_a <= m.t_start <= t_b]
        steps += [s for s in est.steps if t_a <= _lift_start(s, est.moves) <= t_b]
        feet += [f for f in est.footfalls if t_a <= f.t_down <= t_b]
        segs += [g for g in est.segments if t_a <= g.t_start <= t_b]
        span = f"window {k + 1}/{len(wins)} ({t_a - t[0]:.0f}-{t_b - t[0]:.0f} s): "
        warnings += [span + w for w in est.warnings if w not in src.meta.warnings]
        if est.yaw_drift_rad_s is not None:
            drift.append((est.yaw_drift_rad_s, cb - ca))
        if k + 1 < len(wins):
            pose = est.base_pose_presag[wins[k + 1][0] - ra]
            yaw = float(Rotation.from_quat(pose[3:]).as_euler("ZYX")[0])
            start = (float(pose[0]), float(pose[1]), yaw)
        if progress is not None:
            progress(cb // 2, n)  # pass 1: the first half of the work
        del tel, est
    for w in writers.values():
        w.close()
    assert first is not None
    check = stats.finish(robot.tau_max_nm, robot.joint_names)
    bias = np.where(np.isfinite(check.bias_nm), check.bias_nm, 0.0)
    meas = {name: NpyAppender(work / f"{name}.npy", shape, np.dtype(float)) for name, shape in
            (("tau_measured", (n, robot.n_joints)), ("tau_ratio_measured", (n, robot.n_joints)),
             ("max_tau_ratio_measured", (n,)))}
    max_m = np.full(n, np.nan)
    crit_m = np.full(n, -1, dtype=int)
    writer: pq.ParquetWriter | None = None
    cols_e = [f"effort.{name}" for name in robot.joint_names]
    try:
        for _, ca, cb, _ in wins:
            eff = src.read(ca, cb, cols_e)
            effort = np.stack([eff[c] for c in cols_e], axis=1).astype(float)
            tau_m = effort - bias
            ratio = torque_ratios(tau_m, robot.tau_max_nm)
            rows = {name: read_rows(work / f"{name}.npy", ca, cb) for name in PER_SAMPLE
                    if name in writers}
            contact, valid = rows["in_contact"], rows["valid"]
            crit = critical_joint(np.where(np.isfinite(ratio), ratio, -np.inf), contact,
                                  robot.joints_per_leg)
            ok = valid & np.isfinite(crit.max_ratio)
            max_m[ca:cb] = np.where(ok, crit.max_ratio, np.nan)
            crit_m[ca:cb] = np.where(ok, crit.joint_index, -1)
            for name, block in (("tau_measured", tau_m), ("tau_ratio_measured", ratio),
                                ("max_tau_ratio_measured", max_m[ca:cb])):
                meas[name].append(block)
            rows.update(tau_measured=tau_m, tau_ratio_measured=ratio,
                        max_tau_ratio_measured=max_m[ca:cb])
            table = pa.Table.from_pydict(sample_columns(rows, robot.joint_names))
            if writer is None:
                writer = pq.ParquetWriter(out_dir / PARQUET, table.schema, compression="zstd")
            writer.write_table(table)
            if progress is not None:
                progress((n + cb) // 2, n)
    finally:
        if writer is not None:
            writer.close()
        for w in meas.values():
            w.fh.close()
    for w in meas.values():
        w.close()
    np.save(work / "effort_bias.npy", check.bias_nm)
    np.save(work / "effort_bias_sigma.npy", check.sigma_nm)
    np.save(work / "initial_contacts_world_m.npy", first.initial_contacts_world_m)
    np.save(work / "joint_names.npy", np.array(robot.joint_names))
    with zipfile.ZipFile(out_dir / NPZ, "w", compression=zipfile.ZIP_STORED,
                         allowZip64=True) as zf:
        for name in (*ARRAYS, "joint_names"):
            zf.write(work / f"{name}.npy", arcname=f"{name}.npy")
    arrays = {name: np.load(work / f"{name}.npy", mmap_mode="r") for name in ARRAYS}
    # (memory-mapped for the summary: only its (N,) arrays are touched)
    moves_m, steps_m = with_measured_peaks(*renumbered(moves, steps), t, max_m, crit_m,
                                           robot.joint_names)
    for f in sorted(check.flagged, key=lambda f: str(f["joint"])):
        warnings.append(f"torque sensor {f['joint']} looks {f['reason']}: its effort does not "
                        "follow the model's torque within its noise; check the sensor")
    total = sum(c for _, c in drift)
    segments, footfalls = renumber(segs, feet, moves_m)
    summary = replace(
        first, **{name: arrays[name] for name in ARRAYS}, moves=moves_m, steps=steps_m,
        flagged_sensors=check.flagged, ingest=src.meta.to_dict(), segments=segments,
        footfalls=footfalls,
        warnings=[w for w in warnings if not (w.startswith("window") and "torque sensor" in w)],
        yaw_drift_rad_s=(sum(d * c for d, c in drift) / total) if total else None)
    write_summary_files(summary, out_dir)
    return summary


def _lift_start(step: EstimatedStep, moves: tuple[EstimatedMove, ...]) -> float:
    """Start time of the step's lift (the step's own start may be its shift's)."""
    return next((m.t_start for m in moves if m.kind == "lift" and m.step == step.step),
                step.t_start)


def discard_work(out_dir: Path) -> None:
    """Remove the work files of :func:`estimate_log` from ``out_dir``."""
    shutil.rmtree(out_dir / ".work", ignore_errors=True)
