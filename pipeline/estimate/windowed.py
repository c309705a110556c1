"""A log of any length -> its estimate, window by window, in bounded memory: the one
estimate every command runs (``swaylab estimate``, ``run``, ``batch``, ``export``).

In: a log path, a Telemetry in memory or the rows of an opened log
(:mod:`pipeline.estimate.sources`), a robot, the topic mapping, springs, payload, a window
length and optionally an output directory. Out: the summary
:class:`~pipeline.estimate.container.Estimate` (its big arrays memory-mapped from the work
files) and, with ``out_dir``, the files of :mod:`pipeline.estimate.files` (``estimate.npz``,
``estimate.parquet``, ``moves.csv``, ``estimate.json``), equal in layout to
:func:`~pipeline.estimate.files.write_estimate` of one in-memory :func:`estimate`.

How: a log path is ingested straight to a temporary Parquet file in bounded memory
(:func:`open_log`, :func:`pipeline.ingest.stream.stream_to_file`). Pass 1 reads it back in
windows of ``window_s`` with ``MARGIN_S`` of context on both sides, estimates each (the
odometry of a window starts at the pose the previous window found for its first sample), keeps
the core rows, appends them to ``.npy`` files and feeds the torque-sensor statistics
(:class:`~pipeline.estimate.torque_sensors.SensorStats`); a move or step belongs to the
window in whose core it starts (the margin holds all of it). Pass 2, once the whole log's
bias is known, adds the measured torques (and writes ``estimate.parquet`` row group by row
group). Memory: about one window's arrays (300 s at 100 Hz: 30k samples + margins).
Parallel: steps 1-4 of each window (:func:`~pipeline.estimate.prepare.prepare_estimate`,
up to the pre-sag pose, about a third of the work) are chained here, window after window, as
the odometry needs; steps 5-8 (:func:`~pipeline.estimate.api.estimate_prepared`: statics, IMU
check, sensors, moves, ground stiffness, slips) run for up to ``workers`` windows at once in
forked processes (:mod:`pipeline.estimate.forked`), which write their core rows to
``work/window<k>/`` and hand back the rest; pass 1 takes them in window order. Each window is
computed from exactly the inputs it has when the windows run one after the other (its rows
and its start pose, the predecessor's pre-sag pose at its first row, which steps 5-8 never
change), and the sensor statistics are fed in window order, so the result is the same bit for
bit for any ``workers`` (tested). Memory: one window here, one per worker.
Differences to one whole-log :func:`estimate` (the same on a log shorter than one window):
the IMU smoother and the still-period test run per window (with margins), and the odometry
is re-anchored at every window start.
"""

from __future__ import annotations

import functools
import itertools
import shutil
import tempfile
import zipfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.estimate import forked
from pipeline.estimate.api import estimate_prepared
from pipeline.estimate.container import (
    Estimate,
    EstimatedFootfall,
    EstimatedMove,
    EstimatedSegment,
    EstimatedSlip,
    EstimatedStep,
)
from pipeline.estimate.errors import EstimateOptionError, TelemetryValueError
from pipeline.estimate.files import (
    ARRAYS,
    NPZ,
    PARQUET,
    PER_SAMPLE,
    sample_columns,
    write_summary_files,
)
from pipeline.estimate.moves import renumbered, with_measured_peaks
from pipeline.estimate.prepare import Options, Prepared, prepare_estimate
from pipeline.estimate.segments import renumber
from pipeline.estimate.sources import (
    NpyAppender,
    TelemetryFile,
    TelemetryInMemory,
    TelemetryRows,
    read_rows,
)
from pipeline.estimate.terrain import GROUND_OPTIONS
from pipeline.estimate.torque_sensors import SensorStats, default_springs_warning
from pipeline.ingest.mapping import TopicMapping
from pipeline.ingest.telemetry import Telemetry
from pipeline.robot.model import Robot
from pipeline.statics.springs import Springs, kgf_per_mm_text
from pipeline.statics.torques import critical_joint, torque_ratios

WINDOW_S = 300.0
MARGIN_S = 30.0
"""Context each side of a window's core, s (longer than any step: shift + lift + swing +
plant with holds)."""
MEASURED = ("tau_measured", "tau_ratio_measured", "max_tau_ratio_measured")
GLOBAL = ("effort_bias", "effort_bias_sigma", "initial_contacts_world_m")
_PASS1 = tuple(name for name in ARRAYS if name not in MEASURED and name not in GLOBAL)
"""The per-sample arrays pass 1 writes (pass 2 adds the measured ones)."""
TELEMETRY = "telemetry.parquet"
"""The streamed ingest's file in the work directory (removed when the estimate is done)."""

ProgressFn = Callable[[int, int], None]


def window_rows(t: np.ndarray, window_s: float) -> list[tuple[int, int, int, int]]:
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


def open_log(log: str | Path, work_dir: Path, robot: Robot, mapping: TopicMapping | None = None,
             progress: ProgressFn | None = None) -> TelemetryFile:
    """Ingest ``log`` in bounded memory into ``work_dir/telemetry.parquet``
    (:func:`pipeline.ingest.stream.stream_to_file`, every log streamed, whatever its size, so
    that every command sees the same rows; uncompressed, as a work file) and open it for
    :func:`estimate_log`.

    The log's joint names are read through the robot file's ``[log_names]`` under
    ``mapping``'s renames. Raises the IngestError subclasses of
    :func:`pipeline.ingest.ingest`."""
    from pipeline.ingest.mapping import with_robot_log_names
    from pipeline.ingest.stream import stream_to_file

    path = work_dir / TELEMETRY
    res = stream_to_file(log, path, with_robot_log_names(mapping, robot),
                         joint_names=robot.joint_names, progress=progress, work_file=True)
    return TelemetryFile(path, robot.joint_names, res.metadata)


def estimate_log(source: str | Path | Telemetry | TelemetryRows, robot: Robot, *,
                 out_dir: Path | None = None, work_dir: Path | None = None,
                 mapping: TopicMapping | None = None, springs: Springs | None = None,
                 springs_source: str | None = None, payload_kg: float = 0.0,
                 payload_xyz_m: np.ndarray | None = None, window_s: float = WINDOW_S,
                 progress: ProgressFn | None = None,
                 ingest_progress: ProgressFn | None = None,
                 judge_sensors: bool | None = None,
                 imu_mounting_rotvec_rad: np.ndarray | None = None,
                 ground: str = "auto", workers: int | None = None) -> Estimate:
    """The estimate of a log of any length, window by window (module docstring): what every
    command runs (``estimate``, ``run``, ``batch``, ``export``), so that they agree.

    Args:
        source: a log path (ingested by :func:`open_log`), a Telemetry in memory, or the
            rows of an opened log (:class:`~pipeline.estimate.sources.TelemetryRows`).
        out_dir: an existing directory that receives the estimate files (``estimate.npz``,
            ``.parquet``, ``moves.csv``, ``.json``); None writes none.
        work_dir: where the per-sample ``.npy`` arrays are built (NAME.npy for each name of
            :data:`~pipeline.estimate.files.ARRAYS`); kept for the caller, who removes it
            (:func:`discard_work`). None: a temporary directory removed before returning.
        window_s: window length, s (> 0); each window sees :data:`MARGIN_S` either side.
        mapping, springs, springs_source, payload_kg, payload_xyz_m: as
            :func:`pipeline.estimate.estimate`. progress(done, total): samples estimated.
        judge_sensors: judge the torque sensors against the model (None: when ``springs``
            are given; as :func:`pipeline.estimate.estimate`).
        imu_mounting_rotvec_rad: (3,) the IMU's mounting in {R}, rad (the springs file's
            ``[imu]`` table); as :func:`pipeline.estimate.estimate`.
        ground: ``flat``, ``slope`` or ``auto`` (default): the ground model, as
            :func:`pipeline.estimate.estimate` (each window decides ``auto`` on its own).
        ingest_progress: the ingest's progress when ``source`` is a path.
        workers: processes that estimate windows at once (module docstring; None: the usable
            cores, at most :data:`~pipeline.estimate.forked.MAX_WORKERS`; 1: one after the
            other in this process). The result is the same for any number.

    Returns the summary Estimate: its (N, ...) arrays are memory-mapped from the work files
    (valid after those are removed, on POSIX systems, until the Estimate is dropped); touch
    only the (N,) ones or row ranges to keep the memory bounded.

    Raises TelemetryValueError (a bad window length), EstimateOptionError (a bad ``ground``),
    and what ingest and
    :func:`pipeline.estimate.estimate` raise.
    """
    if not (0.0 < window_s < float("inf")):
        raise TelemetryValueError(f"window length {window_s:g} s: give a positive, finite "
                                  "number of seconds (default 300)")
    if ground not in GROUND_OPTIONS:
        raise EstimateOptionError(f"ground {ground!r}: choose one of "
                                  f"{', '.join(GROUND_OPTIONS)}")
    own = work_dir is None
    work = (work_dir if work_dir is not None
            else out_dir / ".work" if out_dir is not None
            else Path(tempfile.mkdtemp(prefix="swaylab-estimate-")))
    work.mkdir(parents=True, exist_ok=True)
    try:
        if isinstance(source, str | Path):
            src: TelemetryRows = open_log(source, work, robot, mapping, ingest_progress)
        elif isinstance(source, Telemetry):
            src = TelemetryInMemory(source)
        else:
            src = source
        judge = (springs is not None) if judge_sensors is None else judge_sensors
        settings = _Settings(robot, Options(
            springs=springs, springs_source=springs_source, payload_kg=payload_kg,
            payload_xyz_m=payload_xyz_m, judge_sensors=judge,
            imu_mounting_rotvec_rad=imu_mounting_rotvec_rad, ground=ground))
        wins = window_rows(src.t, window_s)
        first = _first_pass(src, wins, work, settings, progress,
                            forked.default_workers() if workers is None else workers)
        measured = _measured_pass(src, wins, work, out_dir, robot, first.stats, judge,
                                  progress)
        return _summary(src, work, out_dir, robot, first, measured)
    finally:
        (work / TELEMETRY).unlink(missing_ok=True)
        if own:
            shutil.rmtree(work, ignore_errors=True)


@dataclass(frozen=True)
class _Settings:
    """What every window is estimated with."""

    robot: Robot
    options: Options


@dataclass
class _FirstPass:
    """Pass 1's result: the first window's Estimate (for the summary's scalars), the moves,
    steps and warnings found, the yaw drift per window (rad/s, core samples) and the sensor
    statistics."""

    first: Estimate
    moves: list[EstimatedMove]
    steps: list[EstimatedStep]
    warnings: list[str]
    drift: list[tuple[float, int]]
    stats: SensorStats
    feet: list[EstimatedFootfall] = field(default_factory=list)
    segs: list[EstimatedSegment] = field(default_factory=list)
    slips: list[EstimatedSlip] = field(default_factory=list)


@dataclass
class _Measured:
    """Pass 2's result: the sensor check (bias, sigma, flags) and the measured peak ratio
    (N,) and its joint (N,) int (-1 where none)."""

    check: Any
    max_m: np.ndarray
    crit_m: np.ndarray


@dataclass(frozen=True)
class _Window:
    """What a window's estimate hands pass 1 besides its core rows (written to
    ``work/window<k>/NAME.npy``, with the robot-ordered ``effort``): what starts in its core,
    its warnings (prefixed), its yaw drift and core size, and for the first window the
    Estimate without its per-sample arrays (the summary's scalars)."""

    rows: Path
    moves: list[EstimatedMove]
    steps: list[EstimatedStep]
    feet: list[EstimatedFootfall]
    segs: list[EstimatedSegment]
    slips: list[EstimatedSlip]
    warnings: list[str]
    drift: tuple[float, int] | None
    first: Estimate | None


def _finish_window(prep: Prepared, k: int, win: tuple[int, int, int, int], n_windows: int,
                   t0: float, work: Path, robot: Robot, known: tuple[str, ...]) -> _Window:
    """Steps 5-8 of window ``k`` on its prepared steps 1-4 (in a worker process or here):
    its core rows written to ``work/window<k>/``, the rest returned."""
    ra, ca, cb, _ = win
    est = estimate_prepared(prep)
    core = slice(ca - ra, cb - ra)
    rows = work / f"window{k}"
    rows.mkdir(exist_ok=True)
    for name in _PASS1:
        np.save(rows / f"{name}.npy", np.asarray(getattr(est, name))[core])
    np.save(rows / "effort.npy", np.asarray(prep.telemetry.effort, dtype=float)[core][:, prep.cols])
    t_a, t_b = float(est.t[ca - ra]), float(est.t[cb - 1 - ra])
    span = f"window {k + 1}/{n_windows} ({t_a - t0:.0f}-{t_b - t0:.0f} s): "
    first = None if k else replace(est, **{name: np.asarray(getattr(est, name))[:0]
                                           for name in ARRAYS if name not in GLOBAL})
    return _Window(
        rows, [m for m in est.moves if t_a <= m.t_start <= t_b],
        [st for st in est.steps if t_a <= _lift_start(st, est.moves) <= t_b],
        [f for f in est.footfalls if t_a <= f.t_down <= t_b],
        [g for g in est.segments if t_a <= g.t_start <= t_b],
        [sl for sl in est.slips if t_a <= sl.t_start <= t_b],
        [span + w for w in est.warnings if w not in known],
        None if est.yaw_drift_rad_s is None else (est.yaw_drift_rad_s, cb - ca), first)


def _first_pass(src: TelemetryRows, wins: list[tuple[int, int, int, int]], work: Path,
                s: _Settings, progress: ProgressFn | None, workers: int) -> _FirstPass:
    """Estimate every window (steps 1-4 chained here, window after window, each starting at
    the pre-sag pose its predecessor found; steps 5-8 in up to ``workers`` forked processes,
    :mod:`pipeline.estimate.forked`); append the core rows to ``work/NAME.npy`` in window
    order; keep the moves and steps (those starting in its core), warnings and sensor
    statistics."""
    t, n, robot = src.t, len(src.t), s.robot
    known = tuple(src.metadata.warnings)

    def jobs() -> Iterator[Callable[[], _Window]]:
        start: tuple[float, float, float] | None = None
        for k, (ra, ca, cb, rb) in enumerate(wins):
            prep = prepare_estimate(src.telemetry(ra, rb), robot, s.options,
                                    start_xy_yaw=start)
            if k + 1 < len(wins):
                pose = prep.presag_pose(wins[k + 1][0] - ra)
                yaw = float(Rotation.from_quat(pose[3:]).as_euler("ZYX")[0])
                start = (float(pose[0]), float(pose[1]), yaw)
            yield functools.partial(_finish_window, prep, k, (ra, ca, cb, rb), len(wins),
                                    float(t[0]), work, robot, known)
            del prep

    writers: dict[str, NpyAppender] = {}
    out = _FirstPass(first=None, moves=[], steps=[],  # type: ignore[arg-type]
                     warnings=list(known), drift=[], stats=SensorStats(robot.n_joints))
    for k, win in enumerate(forked.in_order(jobs(), workers)):
        block = {name: np.load(win.rows / f"{name}.npy") for name in (*_PASS1, "effort")}
        for name in _PASS1:
            arr = block[name]
            if name not in writers:
                writers[name] = NpyAppender(work / f"{name}.npy", (n, *arr.shape[1:]), arr.dtype)
            writers[name].append(arr)
        out.stats.add(block["effort"], block["tau"], block["still"], block["valid"])
        shutil.rmtree(win.rows, ignore_errors=True)
        out.first = win.first if win.first is not None else out.first
        out.moves += win.moves
        out.steps += win.steps
        out.feet += win.feet
        out.segs += win.segs
        out.slips += win.slips
        out.warnings += win.warnings
        if win.drift is not None:
            out.drift.append(win.drift)
        if progress is not None:
            progress(wins[k][2] // 2, n)  # pass 1: the first half of the work
    for w in writers.values():
        w.close()
    return out


def _measured_pass(src: TelemetryRows, wins: list[tuple[int, int, int, int]], work: Path,
                   out_dir: Path | None, robot: Robot, stats: SensorStats,
                   judge: bool, progress: ProgressFn | None) -> _Measured:
    """With the whole log's sensor bias: the measured torques, ratios and peaks per window,
    appended to ``work/NAME.npy``; ``out_dir/estimate.parquet`` written row group by row
    group when ``out_dir`` is given."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    n = len(src.t)
    check = stats.finish(robot.tau_max_nm, robot.joint_names, judge=judge)
    bias = np.where(np.isfinite(check.bias_nm), check.bias_nm, 0.0)
    meas = {name: NpyAppender(work / f"{name}.npy", shape, np.dtype(float)) for name, shape in
            (("tau_measured", (n, robot.n_joints)), ("tau_ratio_measured", (n, robot.n_joints)),
             ("max_tau_ratio_measured", (n,)))}
    out = _Measured(check, np.full(n, np.nan), np.full(n, -1, dtype=int))
    writer: pq.ParquetWriter | None = None
    names = [name for name in PER_SAMPLE if name not in MEASURED] if out_dir is not None \
        else ["in_contact", "valid"]
    try:
        for _, ca, cb, _ in wins:
            tau_m = src.effort(ca, cb, robot.joint_names) - bias
            ratio = torque_ratios(tau_m, robot.tau_max_nm)
            rows = {name: read_rows(work / f"{name}.npy", ca, cb) for name in names}
            crit = critical_joint(np.where(np.isfinite(ratio), ratio, -np.inf),
                                  rows["in_contact"], robot.joints_per_leg)
            ok = rows["valid"] & np.isfinite(crit.max_ratio)
            out.max_m[ca:cb] = np.where(ok, crit.max_ratio, np.nan)
            out.crit_m[ca:cb] = np.where(ok, crit.joint_index, -1)
            block = {"tau_measured": tau_m, "tau_ratio_measured": ratio,
                     "max_tau_ratio_measured": out.max_m[ca:cb]}
            for name, values in block.items():
                meas[name].append(values)
            if out_dir is not None:
                table = pa.Table.from_pydict(sample_columns({**rows, **block},
                                                            robot.joint_names))
                if writer is None:
                    writer = pq.ParquetWriter(out_dir / PARQUET, table.schema,
                                              compression="zstd")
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
    return out


def _summary(src: TelemetryRows, work: Path, out_dir: Path | None, robot: Robot,
             p1: _FirstPass, p2: _Measured) -> Estimate:
    """The whole log's Estimate (arrays memory-mapped from ``work``); with ``out_dir``, its
    ``estimate.npz`` (the work arrays zipped), ``moves.csv`` and ``estimate.json``."""
    check = p2.check
    np.save(work / "effort_bias.npy", check.bias_nm)
    np.save(work / "effort_bias_sigma.npy", check.sigma_nm)
    np.save(work / "initial_contacts_world_m.npy", p1.first.initial_contacts_world_m)
    np.save(work / "joint_names.npy", np.array(robot.joint_names))
    if out_dir is not None:
        with zipfile.ZipFile(out_dir / NPZ, "w", compression=zipfile.ZIP_STORED,
                             allowZip64=True) as zf:
            for name in (*ARRAYS, "joint_names"):
                zf.write(work / f"{name}.npy", arcname=f"{name}.npy")
    arrays = {name: np.load(work / f"{name}.npy", mmap_mode="r") for name in ARRAYS}
    # (memory-mapped for the summary: only its (N,) arrays are touched)
    moves_m, steps_m = with_measured_peaks(*renumbered(p1.moves, p1.steps), src.t, p2.max_m,
                                           p2.crit_m, robot.joint_names)
    warnings = list(p1.warnings)
    for f in sorted(check.flagged, key=lambda f: str(f["joint"])):
        warnings.append(f"torque sensor {f['joint']} looks {f['reason']}: its effort does not "
                        "follow the model's torque within its noise; check the sensor")
    if not check.judged:
        warnings.append(default_springs_warning(kgf_per_mm_text(float(np.max(
            p1.first.springs.k_zz_n_per_m)))))  # once, not per window (filtered below)
    total = sum(c for _, c in p1.drift)
    segments, footfalls = renumber(p1.segs, p1.feet, moves_m)
    summary = replace(
        p1.first, **{name: arrays[name] for name in ARRAYS}, moves=moves_m, steps=steps_m,
        flagged_sensors=check.flagged, sensors_judged=check.judged,
        ingest=src.metadata.to_dict(), segments=segments, footfalls=footfalls,
        slips=tuple(p1.slips),
        warnings=[w for w in warnings if not (w.startswith("window") and "torque sensor" in w)],
        yaw_drift_rad_s=(sum(d * c for d, c in p1.drift) / total) if total else None)
    if out_dir is not None:
        write_summary_files(summary, out_dir)
    return summary


def _lift_start(step: EstimatedStep, moves: tuple[EstimatedMove, ...]) -> float:
    """Start time of the step's lift (the step's own start may be its shift's)."""
    return next((m.t_start for m in moves if m.kind == "lift" and m.step == step.step),
                step.t_start)


def discard_work(out_dir: Path) -> None:
    """Remove ``out_dir/.work`` (what :func:`estimate_log` leaves in ``out_dir`` when it is
    interrupted)."""
    shutil.rmtree(out_dir / ".work", ignore_errors=True)
