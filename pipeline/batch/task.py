"""The work of one log, run on a Dask worker: ingest -> estimate -> the log's folder -> its row.

The log is estimated by :func:`pipeline.estimate.estimate_log` (streamed ingest, windows of
``settings.window_s``: the numbers of ``swaylab estimate``, in bounded memory) into a work
folder beside the log's folder, whose estimate files are then moved into the folder.

In: a :class:`LogJob` (the log's absolute path, its output folder, its content hash and the
:class:`~pipeline.batch.settings.BatchSettings`). Out: the log's results row (a plain dict,
:mod:`pipeline.batch.rows`), after its folder (:mod:`pipeline.batch.folder`) has been swapped in.

:func:`process_log` never raises for a bad log: any failure of ingest, estimation or writing
becomes an ``error`` row (swaylab's typed errors keep their one-line message; anything else is
reported as an internal error with its type), so one log never ends the batch. The worker
needs the log and the output directory at the same paths (a shared file system).
"""

from __future__ import annotations

import shutil
import time
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.batch.figure import tau_ratio_svg
from pipeline.batch.folder import ESTIMATE_DIR, identity, work_dir, write_folder
from pipeline.batch.pages import render_log_page
from pipeline.batch.rows import error_row, ok_row
from pipeline.batch.runkind import run_kind
from pipeline.batch.settings import BatchSettings
from pipeline.errors import SwaylabError
from pipeline.estimate import Estimate, estimate_log
from pipeline.robot.model import Robot, default_robot, load_robot_file


@dataclass(frozen=True)
class LogJob:
    """One log to process: ``log`` and ``folder`` are absolute paths (as text)."""

    log: str
    folder: str
    content_hash: str
    settings: BatchSettings


@cache
def worker_robot(robot_file: str | None = None) -> Robot:
    """The robot of ``robot_file`` (a robot file's path; None: the shipped ATHLETE), loaded
    once per worker process and file."""
    return default_robot() if robot_file is None else load_robot_file(robot_file)


def internal_message(err: BaseException) -> str:
    """One line for a failure that is not a swaylab error (a bug or a library failure)."""
    return f"internal error: {type(err).__name__}: {err}"


def write_error_folder(job: LogJob, row: dict[str, Any]) -> None:
    """Write the folder of a failed log (its page shows the error); never raises."""
    settings = job.settings.to_dict()
    ident = identity(job.log, job.content_hash, job.settings.fingerprint())
    try:
        write_folder(Path(job.folder), ident, row,
                     lambda files: render_log_page(row, settings, files=files))
    except (SwaylabError, OSError):
        pass  # the row still reaches the results table


def _move_estimate_files(estimate_dir: Path, tmp: Path) -> list[str]:
    """Move the written ``estimate_dir`` into the folder being built at ``tmp``; the files'
    names relative to the folder."""
    (tmp / ESTIMATE_DIR).unlink(missing_ok=True)
    estimate_dir.rename(tmp / ESTIMATE_DIR)
    return sorted(p.relative_to(tmp).as_posix() for p in (tmp / ESTIMATE_DIR).rglob("*")
                  if p.is_file() and not p.name.startswith("."))


def _has_calibration_ranges(ingest_meta: dict[str, Any]) -> bool:
    """Whether ingest read calibration Range readings (corner heights or tire compressions)
    from the log: its metadata's topics by role and message counts."""
    topics = ingest_meta.get("topics") or {}
    counts = ingest_meta.get("message_counts") or {}
    return any(int(counts.get(topic) or 0) > 0 for role, topic in topics.items()
               if role in ("corner_heights", "tire_compression"))


def _page(est: Estimate, row: dict[str, Any], settings: dict[str, Any], files: list[str],
          kind_note: str = "") -> str:
    svg = tau_ratio_svg(est.t, est.max_tau_ratio, est.max_tau_ratio_measured,
                        [(m.t_start, m.t_end) for m in est.moves])
    return render_log_page(row, settings, moves=[m.to_dict() for m in est.moves],
                           warnings=est.warnings, flagged=est.flagged_sensors, files=files,
                           figure_svg=svg, t0_s=float(est.t[0]) if len(est) else 0.0,
                           kind_note=kind_note, sensors_judged=est.sensors_judged)


def process_log(job: LogJob) -> dict[str, Any]:
    """Ingest, estimate and write one log; return its row (``ok`` or ``error``)."""
    start = time.perf_counter()
    folder = Path(job.folder).name
    s = job.settings
    work = work_dir(Path(job.folder))
    try:
        shutil.rmtree(work, ignore_errors=True)  # a worker that died on this log left it
        (work / ESTIMATE_DIR).mkdir(parents=True)
        robot = worker_robot(s.robot_file)
        est = estimate_log(job.log, robot, out_dir=work / ESTIMATE_DIR,
                           mapping=s.mapping, springs=s.springs, payload_kg=s.payload_kg,
                           springs_source=None if s.springs is None else s.springs_source,
                           window_s=s.window_s, ground=s.ground,
                           imu_mounting_rotvec_rad=None if s.imu_mounting_rotvec_rad is None
                           else np.asarray(s.imu_mounting_rotvec_rad, dtype=float))
        kind, note = run_kind(_has_calibration_ranges(est.ingest), est.base_pose, est.valid,
                              robot.wheel_radius_m)
        settings = s.to_dict()
        ident = identity(job.log, job.content_hash, s.fingerprint())
        row = ok_row(job.log, folder, job.content_hash, est, est.ingest,
                     time.perf_counter() - start, run_kind=kind)
        row["robot"] = str(est.robot.get("name", robot.name))
        write_folder(Path(job.folder), ident, row,
                     lambda files: _page(est, row, settings, files, note),
                     lambda tmp: _move_estimate_files(work / ESTIMATE_DIR, tmp))
        return row
    except SwaylabError as err:
        row = error_row(job.log, folder, job.content_hash, err, time.perf_counter() - start)
    except Exception as err:  # a bug or a library failure: still one error row
        row = error_row(job.log, folder, job.content_hash, err, time.perf_counter() - start,
                        message=internal_message(err))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    row["robot"] = str(s.robot.get("name", "ATHLETE"))
    write_error_folder(job, row)
    return row
