"""``swaylab ingest LOG -o OUT``: a field log -> aligned telemetry (Parquet, CSV or NPZ).

In: command-line arguments. Out: the telemetry file(s), a short summary on stdout, a progress
bar counted in messages on stderr. Parquet and CSV are streamed window by window in bounded
memory (:func:`pipeline.ingest.stream.ingest_to_file`); NPZ cannot be appended, so it is built
in memory (:func:`pipeline.ingest.ingest` + :func:`pipeline.ingest.export.write_telemetry`).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from pipeline.cli.progress import Progress
from pipeline.errors import UsageError
from pipeline.ingest import TopicMapping, ingest
from pipeline.ingest.export import EXTENSIONS, write_telemetry
from pipeline.ingest.stream import stream_to_file

EXAMPLES = """examples:
  swaylab ingest walk.mcap -o walk.parquet
  swaylab ingest walk_bag/ -o walk.npz --imu /xsens/imu
  swaylab ingest walk.bag -o walk.csv --mapping site.toml --overwrite
"""


def add_mapping_arguments(parser: argparse.ArgumentParser) -> None:
    """The topic-mapping options shared by ``inspect`` and ``ingest``."""
    group = parser.add_argument_group("topic mapping (defaults: DESIGN.md; flags beat --mapping)")
    group.add_argument("--mapping", metavar="TOML", type=Path,
                       help="mapping file with [topics] and [types] tables")
    group.add_argument("--joint-states", metavar="TOPIC", help="sensor_msgs/JointState topic")
    group.add_argument("--imu", metavar="TOPIC", help="sensor_msgs/Imu topic ('' = none)")
    group.add_argument("--corner-heights", metavar="TOPIC", help="sensor_msgs/Range topic")
    group.add_argument("--tire-compression", metavar="TOPIC", help="sensor_msgs/Range topic")
    group.add_argument("--msg", metavar="TYPE=FILE", action="append", default=[],
                       help="register a .msg definition, e.g. my_msgs/msg/Foo=Foo.msg "
                            "(repeatable)")


def mapping_from_args(args: argparse.Namespace) -> TopicMapping:
    """Defaults, then ``--mapping``, then the flags."""
    mapping = TopicMapping()
    if args.mapping is not None:
        mapping = TopicMapping.from_toml(args.mapping, mapping)
    files: list[tuple[str, Path]] = []
    for item in args.msg:
        name, sep, file = item.partition("=")
        if not sep or name.count("/") != 2 or not file:
            raise UsageError(f"--msg {item!r}: expected TYPE=FILE, e.g. my_msgs/msg/Foo=Foo.msg")
        files.append((name, Path(file)))
    topics: dict[str, str | None] = {
        "joint_states": args.joint_states, "imu": args.imu,
        "corner_heights": args.corner_heights, "tire_compression": args.tire_compression}
    return mapping.with_overrides(topics=topics, msg_files=files)


def register(subparsers: Any) -> None:
    """Add the ``ingest`` subcommand."""
    parser = subparsers.add_parser(
        "ingest", help="read a field log into aligned telemetry (Parquet/CSV/NPZ)",
        description="Read an MCAP file, ROS 1 bag or ROS 2 bag directory, align every topic "
                    "on the joint-state clock in the robot's joint order, and write it as "
                    "Parquet, CSV or NPZ (chosen by the extension of -o).",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("log", type=Path, help="MCAP file, .bag file or ROS 2 bag directory")
    parser.add_argument("-o", "--output", type=Path, required=True,
                        help=f"output file ({', '.join(EXTENSIONS)})")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing output")
    parser.add_argument("--joint-names", metavar="A,B,...",
                        help="robot joint order (default: the 36 ATHLETE joints)")
    parser.add_argument("--window-s", metavar="S", type=float, default=30.0,
                        help="recorder seconds per streamed window for Parquet/CSV (default "
                             "30; memory grows with it; NPZ is built in memory)")
    parser.add_argument("--no-fast", action="store_true",
                        help="decode every message with rosbags (slow; for cross-checks)")
    add_mapping_arguments(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Ingest ``args.log`` and write ``args.output``; 0 on success."""
    if args.output.suffix.lower() not in EXTENSIONS:
        raise UsageError(f"-o {args.output}: the extension must be one of {', '.join(EXTENSIONS)}")
    if args.output.exists() and not args.overwrite:
        raise UsageError(f"-o {args.output} exists; pass --overwrite or choose another name")
    mapping = mapping_from_args(args)
    names = None
    if args.joint_names:
        names = [n.strip() for n in args.joint_names.split(",") if n.strip()]
    if not args.window_s > 0:
        raise UsageError(f"--window-s {args.window_s:g}: must be > 0 s")
    bar = Progress(0, f"ingest {args.log.name}")
    with bar:
        def progress(done: int, total: int) -> None:
            bar.set(done, total)

        if args.output.suffix.lower() == ".npz":  # NPZ cannot be appended: built in memory
            tel = ingest(args.log, mapping, joint_names=names, progress=progress,
                         fast=not args.no_fast)
        else:
            res = stream_to_file(args.log, args.output, mapping, joint_names=names,
                                 window_s=args.window_s, progress=progress,
                                 overwrite=args.overwrite, fast=not args.no_fast)
    if args.output.suffix.lower() == ".npz":
        written = write_telemetry(tel, args.output, overwrite=args.overwrite)
        meta, samples = tel.metadata, len(tel)
    else:
        meta, samples, written = res.metadata, res.rows, res.files
    print(f"{meta.source}: {meta.format}, {samples} samples x {len(meta.joint_names)} joints, "
          f"{meta.duration_s:.2f} s")
    for line in meta.warnings:
        print(f"  warning: {line}")
    for path in written:
        print(f"wrote {path}")
    return 0
