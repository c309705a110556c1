"""``swaylab ingest LOG -o OUT``: a field log -> aligned telemetry (Parquet, CSV or NPZ).

In: command-line arguments. Out: the telemetry file(s), a short summary on stdout, a progress
bar counted in messages on stderr. Logs up to
:data:`~pipeline.ingest.stream.IN_MEMORY_LOG_BYTES` on disk, and every NPZ, are aligned in
memory (:func:`pipeline.ingest.ingest` + :func:`pipeline.ingest.export.write_telemetry`);
larger logs go to Parquet and CSV window by window in bounded memory
(:func:`pipeline.ingest.stream.stream_to_file`). Every argument and every output file (the CSV
sidecar too) is checked before the log is read.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from pipeline.cli.options import (
    MAPPING_EPILOG,
    add_mapping_arguments,
    add_robot_argument,
    mapping_from_args,
    robot_from_args,
)
from pipeline.errors import UsageError
from pipeline.ingest.outputs import EXTENSIONS

EXAMPLES = """examples:
  swaylab ingest walk.mcap -o walk.parquet
  swaylab ingest walk_bag/ -o walk.npz --imu /xsens/imu
  swaylab ingest walk.bag -o walk.csv --mapping site.toml --overwrite
  swaylab ingest quad.mcap -o quad.parquet --robot quadruped.toml   the quadruped's 12 joints
"""

WINDOW_RANGE_S = (0.1, 86_400.0)
"""Accepted ``--window-s``: from a tenth of a second (each window costs a pass over the
buffered stamps) to a day (the log is then held in memory as a whole)."""


def check_window(window_s: float) -> float:
    """``--window-s`` within :data:`WINDOW_RANGE_S` (finite), else a usage error."""
    lo, hi = WINDOW_RANGE_S
    if not (math.isfinite(window_s) and lo <= window_s <= hi):
        raise UsageError(f"--window-s {window_s:g}: give the streamed window length in "
                         f"seconds, between {lo:g} and {hi:g}")
    return window_s


def register(subparsers: Any) -> None:
    """Add the ``ingest`` subcommand."""
    parser = subparsers.add_parser(
        "ingest", help="read a field log into aligned telemetry (Parquet/CSV/NPZ)",
        description="Read an MCAP file, ROS 1 bag or ROS 2 bag directory, align every topic "
                    "on the joint-state clock in the robot's joint order, and write it as "
                    "Parquet, CSV or NPZ (chosen by the extension of -o; CSV also writes "
                    "OUT.csv.meta.json).",
        epilog=EXAMPLES + "\n" + MAPPING_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("log", type=Path, help="MCAP file, .bag file or ROS 2 bag directory")
    parser.add_argument("-o", "--output", type=Path, required=True,
                        help=f"output file ({', '.join(EXTENSIONS)})")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an earlier ingest output (never the log, never a file "
                             "swaylab did not write)")
    parser.add_argument("--window-s", metavar="S", type=float, default=30.0,
                        help="recorder seconds per streamed window for Parquet/CSV of logs "
                             "over 128 MB (default 30, "
                             f"{WINDOW_RANGE_S[0]:g} to {WINDOW_RANGE_S[1]:g}; memory grows "
                             "with it; smaller logs and NPZ are aligned in memory)")
    parser.add_argument("--no-fast", action="store_true",
                        help="decode every message with rosbags (slow; for cross-checks)")
    add_robot_argument(parser)
    add_mapping_arguments(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Ingest ``args.log`` and write ``args.output``; 0 on success."""
    from pipeline.cli.progress import Progress
    from pipeline.ingest.formats import detect
    from pipeline.ingest.outputs import check_outputs, table_format
    from pipeline.ingest.stream import IN_MEMORY_LOG_BYTES, stream_to_file

    if table_format(args.output) is None:
        raise UsageError(f"-o {args.output}: the extension must be one of {', '.join(EXTENSIONS)}")
    check_window(args.window_s)
    robot = robot_from_args(args)  # the joint order and count; a bad file: one line
    mapping = mapping_from_args(args, robot)
    detect(args.log)  # the log's own problems first (missing, a FIFO, not a log)
    inputs = [args.log, *([args.mapping] if args.mapping else []), *mapping.msg_paths()]
    check_outputs(args.output, inputs=inputs, overwrite=args.overwrite)
    bar = Progress(0, f"ingest {args.log.name}")
    with bar:  # NPZ and logs up to IN_MEMORY_LOG_BYTES in memory, larger ones streamed
        res = stream_to_file(args.log, args.output, mapping, joint_names=robot.joint_names,
                             window_s=args.window_s, progress=lambda d, t: bar.set(d, t),
                             overwrite=args.overwrite, fast=not args.no_fast,
                             in_memory_max_bytes=IN_MEMORY_LOG_BYTES)
    meta = res.metadata
    print(f"{meta.source}: {meta.format}, {res.rows} samples x {len(meta.joint_names)} joints, "
          f"{meta.duration_s:.2f} s")
    for line in meta.warnings:
        print(f"  warning: {line}")
    for path in res.files:
        print(f"wrote {path}")
    return 0
