"""``swaylab batch LOG_OR_GLOB... -o DIR``: many logs through ingest -> estimate on Dask.

In: command-line arguments. Out: ``DIR/results.parquet``, ``DIR/results.csv``,
``DIR/index.html`` and ``DIR/logs/NAME/`` per log (:mod:`pipeline.batch`); a progress bar over
logs on stderr; a summary on stdout. Exit 0 when every log is ``ok``; 1 when some log is an
``error`` row (the tables are complete either way) or the batch could not start.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path
from typing import Any

from pipeline.cli.options import (
    MAPPING_EPILOG,
    add_ground_argument,
    add_mapping_arguments,
    add_payload_argument,
    add_robot_argument,
    add_window_argument,
    mapping_from_args,
    robot_from_args,
)
from pipeline.errors import UsageError

DEFAULT_TIMEOUT_S = 5.0
"""Connection timeout: an unreachable scheduler is reported well within 10 s."""

EPILOG = """examples:
  swaylab batch 'field/*.mcap' -o out/campaign              local cluster, one worker per CPU
  swaylab batch day1/*.bag day2/ -o out/c --springs springs.toml --payload 120
  swaylab batch 'logs/**/*.mcap' -o out/c --scheduler tcp://scheduler-host:8786
  swaylab batch 'logs/*.mcap' -o out/c --calibration cal.mcap --workers 4
  swaylab batch 'site/*.bag' -o out/c --mapping site.toml   topics named otherwise
  swaylab batch 'quad/*.mcap' -o out/q --robot quadruped.toml   another robot's logs

Quote globs so that swaylab expands them (then files that are not logs are skipped). A rerun
with the same settings skips logs whose results are complete and whose content is unchanged;
logs that failed are tried again. With --scheduler, every worker must see the logs and DIR at
the same paths (a shared file system), and the --robot file and its URDF too. A worker that
dies on a log is replaced and the log is retried once; if it dies again the log becomes an
error row (on an existing cluster, its own allowed-failures setting applies). Exit status: 0
when every log is ok, 1 when some log is an error row (the tables are complete either way) or
the batch cannot start.
"""


def register(subparsers: Any) -> None:
    """Add the ``batch`` subcommand."""
    p = subparsers.add_parser(
        "batch", help="estimate many logs on a Dask cluster: one results row and page per log",
        description="Run every log through ingest and estimate on Dask (a local cluster of "
                    "processes by default, or an existing scheduler), and write a results "
                    "table (Parquet and CSV), an index page and one folder per log.",
        epilog=EPILOG + "\n" + MAPPING_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("logs", nargs="+", metavar="LOG_OR_GLOB",
                   help="MCAP file, ROS 1 bag, ROS 2 bag directory, or a quoted glob")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="DIR",
                   help="output directory (new, empty, or an earlier batch to resume)")
    springs = p.add_mutually_exclusive_group()
    springs.add_argument("--springs", type=Path, metavar="FILE",
                         help="springs file (TOML of `swaylab calibrate`, or JSON)")
    springs.add_argument("--calibration", type=Path, metavar="LOG",
                         help="fit the springs from this calibration log first")
    add_payload_argument(p, "payload on the chassis, kg (default 0)")
    add_window_argument(p)
    add_ground_argument(p)
    p.add_argument("--scheduler", metavar="ADDR",
                   help="run on this Dask scheduler (tcp://HOST:PORT) instead of a local cluster")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local worker processes (default: CPU count; never more than the CPUs "
                        "or the available memory allow); with --scheduler, wait for N workers")
    p.add_argument("--connect-timeout", type=float, default=DEFAULT_TIMEOUT_S, metavar="S",
                   help="seconds to wait for the scheduler and its workers (default "
                        f"{DEFAULT_TIMEOUT_S:g})")
    p.add_argument("--overwrite", action="store_true",
                   help="redo every log, also in a DIR made with other settings")
    add_robot_argument(p)
    add_mapping_arguments(p)
    p.set_defaults(func=run)


def _settings(args: argparse.Namespace) -> Any:
    from pipeline.batch import BatchSettings
    from pipeline.robot.identity import robot_identity

    robot = robot_from_args(args)  # a bad robot file: one line, before any work
    mapping = mapping_from_args(args, robot)
    which: dict[str, Any] = {  # the shipped ATHLETE: recorded as no robot file (the default)
        "robot_file": None if robot.is_default else str(Path(args.robot).resolve()),
        "robot": {} if robot.is_default else robot_identity(robot), "ground": args.ground}
    if args.springs is not None:
        from pipeline.fileio.springs_file import read_springs_file

        springs_file = read_springs_file(args.springs, robot.n_legs, robot=robot)
        for note in springs_file.warnings:
            sys.stderr.write(f"swaylab batch: warning: {note}\n")
        mount = springs_file.imu_mounting_rotvec_rad
        return BatchSettings(springs_file.springs, f"file {args.springs}", args.payload, mapping,
                             args.window_s, **which, imu_mounting_rotvec_rad=None if mount is None
                             else (float(mount[0]), float(mount[1]), float(mount[2])))
    if args.calibration is not None:
        from calibration.errors import UnidentifiedError
        from pipeline.batch.calibration import springs_from_calibration
        from pipeline.job.run import unidentified_message

        try:
            springs = springs_from_calibration(args.calibration, robot, mapping)
        except UnidentifiedError as err:  # its hint names an option batch does not take
            raise UnidentifiedError(unidentified_message(err, str(args.calibration)),
                                    err.calibration) from err
        return BatchSettings(springs, f"calibration {args.calibration}", args.payload, mapping,
                             args.window_s, **which)
    return BatchSettings(None, "default", args.payload, mapping, args.window_s, **which)


def run(args: argparse.Namespace) -> int:
    """Execute ``swaylab batch``; returns the exit code."""
    from pipeline.batch import dask_client, expand_logs
    from pipeline.batch.cluster import check_address, local_workers
    from pipeline.batch.run import check_output_dir, finish_batch, plan_batch, run_jobs
    from pipeline.cli.progress import Progress

    if not args.connect_timeout > 0:
        raise UsageError(f"--connect-timeout {args.connect_timeout:g}: must be > 0 s")
    if args.scheduler is not None:
        check_address(args.scheduler)
    logs = expand_logs(args.logs)
    settings = _settings(args)
    check_output_dir(args.output, settings, logs, args.overwrite)  # before starting a cluster
    bar = Progress(len(logs), "swaylab batch", unit="logs")
    workers = args.workers
    if args.scheduler is None:  # local workers: no more than the machine can run
        count = local_workers(args.workers)
        if count.note is not None:
            sys.stderr.write(f"swaylab batch: {count.note}\n")
        workers = count.n
    with bar, contextlib.ExitStack() as stack:
        def connect() -> Any:
            return stack.enter_context(dask_client(args.scheduler, workers,
                                                   timeout_s=args.connect_timeout))

        # an existing cluster is contacted first (an unreachable one fails before any output);
        # a local one is started only when some log is left to compute
        client = connect() if args.scheduler is not None else None
        plan = plan_batch(logs, args.output, settings, overwrite=args.overwrite)
        if plan.jobs:
            run_jobs(plan, client or connect(),
                     progress=lambda done, total: bar.set(done, total))
        bar.set(len(plan.rows), len(logs))
        result = finish_batch(plan)
    n = len(result.rows)
    print(f"{n} logs: {n - result.n_error} ok, {result.n_error} error "
          f"({result.computed} processed, {result.reused} reused from an earlier run)")
    for row in result.rows:
        if row["status"] != "ok":
            named = row["log"] in row["error"] or Path(row["log"]).name in row["error"]
            print(f"  error: {row['error'] if named else row['log'] + ': ' + row['error']}")
    for path in result.files:
        print(f"wrote {path}")
    return 1 if result.n_error else 0
