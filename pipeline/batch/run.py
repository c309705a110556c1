"""Run a batch: every log through ingest -> estimate on Dask, resumable, one row per log.

In: the logs (:func:`pipeline.batch.logs.expand_logs`), the output directory, the
:class:`~pipeline.batch.settings.BatchSettings` and a connected Dask client
(:func:`pipeline.batch.cluster.dask_client`). Out: a :class:`BatchResult`, with
``DIR/results.parquet``, ``DIR/results.csv``, ``DIR/index.html`` and ``DIR/logs/NAME/`` per log.

Order of work: (1) the output directory is checked before anything runs: it must be new, empty,
or an earlier batch (its marker ``.swaylab-output.json`` says ``batch``) made with the same
settings (else :class:`SettingsMismatchError`, unless ``overwrite``) and holding nothing
swaylab did not write (:func:`check_batch_files`; a rerun replaces log folders); no log may
lie inside it.
(2) Each log's content is hashed here, on the client; a log whose folder holds a complete ``ok``
result for the same content and settings is reused, not recomputed. (3) The others are submitted
to the cluster, one task per log (:func:`pipeline.batch.task.process_log`, which turns every
failure of the log into an ``error`` row); a task whose worker died (Dask's ``KilledWorker``
after its retries) or that the cluster lost becomes an ``error`` row written here. (4) When
every log has a row, the tables and the index are written (atomically), rows sorted by log path.
If the run is interrupted, finished folders stay and the next run resumes from them; the tables
are written only when complete. Steps (1)-(2) are :func:`plan_batch`, (3) :func:`run_jobs`,
(4) :func:`finish_batch`; :func:`run_batch` does all three on a given client.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from distributed import Client, as_completed
from distributed.scheduler import KilledWorker

from pipeline.batch.errors import BatchOutputError, SettingsMismatchError
from pipeline.batch.folder import identity, is_log_folder, is_work_dir, reusable_row
from pipeline.batch.logs import BatchLog
from pipeline.batch.pages import render_index
from pipeline.batch.results import CSV, PARQUET, write_results
from pipeline.batch.rows import OK, error_row
from pipeline.batch.settings import BatchSettings
from pipeline.batch.task import LogJob, process_log, write_error_folder
from pipeline.fileio.markers import named
from pipeline.fileio.outputs import (
    MARKER_NAME,
    check_parent,
    foreign_files,
    inside,
    read_marker,
    write_text_atomic,
)

BATCH_COMMAND = "batch"
LOGS_DIR = "logs"
INDEX = "index.html"

ProgressFn = Callable[[int, int], None]
WorkFn = Callable[[LogJob], dict[str, Any]]


@dataclass
class BatchResult:
    """rows: one per log, sorted by log path. computed / reused: logs processed in this run /
    taken from an earlier one. files: the tables and index written."""

    out_dir: Path
    rows: list[dict[str, Any]]
    computed: int = 0
    reused: int = 0
    files: list[Path] = field(default_factory=list)

    @property
    def n_error(self) -> int:
        """Logs whose row is not ``ok``."""
        return sum(1 for r in self.rows if r["status"] != OK)


def check_output_dir(out_dir: Path, settings: BatchSettings, logs: Sequence[BatchLog],
                     overwrite: bool = False) -> bool:
    """Check ``out_dir`` (see the module docstring) without changing anything.

    Returns True when it holds an earlier batch with other settings (to be redone, as
    ``overwrite`` allows).

    Raises:
        BatchOutputError: a file, a non-empty directory that is not a batch output or that
            holds files swaylab did not write, a log inside it, or it inside a bag directory.
        OutputError: a missing or unwritable parent.
        SettingsMismatchError: an earlier batch with other settings, without ``overwrite``.
    """
    for log in logs:
        if inside(log.path, out_dir):
            raise BatchOutputError(f"{log.path} lies inside the output directory {out_dir}; "
                                   "choose an output directory outside the logs")
        if log.path.is_dir() and inside(out_dir, log.path):
            raise BatchOutputError(f"-o {out_dir} lies inside the ROS 2 bag directory "
                                   f"{log.path}; choose an output directory outside the logs")
    if out_dir.exists() and not out_dir.is_dir():
        raise BatchOutputError(f"-o {out_dir} exists and is not a directory; choose another")
    if not out_dir.exists():
        check_parent(out_dir)
        return False
    if not any(out_dir.iterdir()):
        return False
    marker = read_marker(out_dir)
    if marker is None or marker.get("command") != BATCH_COMMAND:
        raise BatchOutputError(f"-o {out_dir} is a non-empty directory that swaylab batch "
                               "did not make; choose a new or empty output directory")
    check_batch_files(out_dir, marker)
    earlier = marker.get("settings")
    earlier = earlier if isinstance(earlier, dict) else {}
    if earlier.get("fingerprint") == settings.fingerprint():
        return False
    if not overwrite:
        raise SettingsMismatchError(
            f"-o {out_dir} holds another batch's results made with other settings "
            f"({settings.describe_difference(earlier)}); pass --overwrite to redo every log "
            "with the new settings, or choose another output directory")
    return True


TOP_FILES = (PARQUET, CSV, INDEX)
"""What a batch writes at the top of its directory, beside ``logs/`` and its marker."""


def check_batch_files(out_dir: Path, marker: dict[str, Any]) -> None:
    """Refuse an earlier batch directory that holds files swaylab did not write, naming them:
    anything at the top beyond the marker's list, anything in ``logs/`` that is not a log
    folder, anything in a log folder beyond its own marker's list. A rerun would replace the
    log folders (and ``--overwrite`` remove those of other logs), so nothing else may be there.
    A worker's hidden scratch folder (``logs/.NAME.estimate-work``, left by a worker killed
    mid-log, e.g. by Ctrl-C) is swaylab's own and is removed first.

    Raises:
        BatchOutputError: such files exist.
        OutputError: a marker of an older swaylab lists no files.
    """
    logs_dir = out_dir / LOGS_DIR
    for scratch in sorted(logs_dir.iterdir()) if logs_dir.is_dir() else []:
        if is_work_dir(scratch):  # a worker killed mid-log (Ctrl-C) left its scratch
            shutil.rmtree(scratch, ignore_errors=True)
    foreign = foreign_files(out_dir, marker, BATCH_COMMAND, own=is_log_folder)
    for folder in sorted(logs_dir.iterdir()) if logs_dir.is_dir() else []:
        if not folder.is_symlink() and is_log_folder(folder):
            inner = foreign_files(folder, read_marker(folder) or {}, BATCH_COMMAND)
            foreign += [f"{LOGS_DIR}/{folder.name}/{e}" for e in inner]
    if foreign:
        raise BatchOutputError(f"-o {out_dir} holds files swaylab batch did not write "
                               f"({named(foreign)}); move them out of it or choose another "
                               "output directory")


def prepare_output_dir(out_dir: Path, settings: BatchSettings, logs: Sequence[BatchLog],
                       overwrite: bool = False) -> None:
    """:func:`check_output_dir`, then create ``out_dir``, drop folders made with other settings
    (``overwrite``) and write the batch marker."""
    if check_output_dir(out_dir, settings, logs, overwrite):
        _remove_stale_folders(out_dir, logs)
    (out_dir / LOGS_DIR).mkdir(parents=True, exist_ok=True)
    marker_text = json.dumps({"command": BATCH_COMMAND, "settings": settings.to_dict(),
                              "files": list(TOP_FILES), "dirs": [LOGS_DIR]},
                             indent=1, sort_keys=True) + "\n"
    write_text_atomic(out_dir / MARKER_NAME, marker_text)


def _remove_stale_folders(out_dir: Path, logs: Sequence[BatchLog]) -> None:
    """With --overwrite: remove log folders of other logs (made with the old settings)."""
    keep = {log.folder for log in logs}
    logs_dir = out_dir / LOGS_DIR
    if not logs_dir.is_dir():
        return
    for child in logs_dir.iterdir():
        if child.name not in keep and child.is_dir() and is_log_folder(child):
            shutil.rmtree(child)


def _job(log: BatchLog, out_dir: Path, content_hash: str, settings: BatchSettings) -> LogJob:
    return LogJob(log=str(log.path), folder=str((out_dir / LOGS_DIR / log.folder).absolute()),
                  content_hash=content_hash, settings=settings)


def lost_task_row(job: LogJob, err: BaseException) -> dict[str, Any]:
    """The row of a log whose task the cluster could not finish (a worker died, ...)."""
    if isinstance(err, KilledWorker):
        what = ("the Dask worker processing it died (and died again on retry); the log may "
                "crash the reader or exhaust memory: run `swaylab estimate` on it alone")
    else:
        what = f"the Dask cluster lost its task ({type(err).__name__}: {err})"
    return error_row(job.log, Path(job.folder).name, job.content_hash, err, message=what)


@dataclass
class BatchPlan:
    """What a batch has to do: ``rows`` known already (reused, unreadable logs) and ``jobs``
    to run, both keyed by the log's position in the sorted list of ``total`` logs."""

    out_dir: Path
    settings: BatchSettings
    total: int
    rows: dict[int, dict[str, Any]] = field(default_factory=dict)
    jobs: dict[int, LogJob] = field(default_factory=dict)
    reused: int = 0


def plan_batch(logs: Sequence[BatchLog], out_dir: str | Path, settings: BatchSettings, *,
               overwrite: bool = False) -> BatchPlan:
    """Prepare the output directory, hash every log, and keep the finished ones.

    Raises the errors of :func:`prepare_output_dir`.
    """
    from pipeline.batch.hashing import content_hash

    out = Path(out_dir)
    prepare_output_dir(out, settings, logs, overwrite)
    plan = BatchPlan(out, settings, len(logs))
    for i, log in enumerate(logs):
        try:
            digest = content_hash(log.path)
        except OSError as err:
            job = _job(log, out, "", settings)
            plan.rows[i] = error_row(job.log, log.folder, "", err,
                                     message=f"{log.path}: cannot read the log ({err.strerror})")
            write_error_folder(job, plan.rows[i])
            continue
        job = _job(log, out, digest, settings)
        earlier = None if overwrite else reusable_row(
            Path(job.folder), identity(job.log, digest, settings.fingerprint()))
        if earlier is not None:
            plan.rows[i] = earlier
            plan.reused += 1
        else:
            plan.jobs[i] = job
    return plan


def run_jobs(plan: BatchPlan, client: Client, *, progress: ProgressFn | None = None,
             work: WorkFn = process_log) -> None:
    """Run ``plan.jobs`` on ``client``'s cluster, one task per log, filling ``plan.rows``.

    ``work`` is the per-log function run on the workers (default :func:`process_log`).
    """
    if progress is not None:
        progress(len(plan.rows), plan.total)
    futures = {client.submit(work, job, pure=False): i for i, job in plan.jobs.items()}
    for future in as_completed(futures):
        i = futures[future]
        try:
            plan.rows[i] = future.result()
        except Exception as err:  # the task itself never raises: the worker or cluster failed
            plan.rows[i] = lost_task_row(plan.jobs[i], err)
            write_error_folder(plan.jobs[i], plan.rows[i])
        if progress is not None:
            progress(len(plan.rows), plan.total)


def finish_batch(plan: BatchPlan) -> BatchResult:
    """Write the tables and the index once every log has a row."""
    missing = [i for i in range(plan.total) if i not in plan.rows]
    if missing:
        raise BatchOutputError(f"{plan.out_dir}: {len(missing)} log(s) have no result yet; "
                               "the tables are written only when every log has one")
    ordered = [plan.rows[i] for i in range(plan.total)]
    files = write_results(plan.out_dir, ordered)
    index = write_text_atomic(plan.out_dir / INDEX,
                              render_index(ordered, plan.settings.to_dict()))
    return BatchResult(plan.out_dir, ordered, computed=len(plan.jobs), reused=plan.reused,
                       files=[*files, index])


def run_batch(logs: Sequence[BatchLog], out_dir: str | Path, settings: BatchSettings,
              client: Client, *, overwrite: bool = False, progress: ProgressFn | None = None,
              work: WorkFn = process_log) -> BatchResult:
    """:func:`plan_batch`, :func:`run_jobs` on ``client``, :func:`finish_batch`.

    A failing log is a row, never an error; raises the errors of :func:`prepare_output_dir`.
    """
    plan = plan_batch(logs, out_dir, settings, overwrite=overwrite)
    run_jobs(plan, client, progress=progress, work=work)
    return finish_batch(plan)
