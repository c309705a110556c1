"""``swaylab export LOG -o OUT.mcap``: the log's messages plus its estimate, for Foxglove.

In: command-line arguments. Out: one MCAP (:mod:`pipeline.export`) holding every topic of the
log and the estimate topics, a progress bar on stderr while the log is read, a summary on
stdout.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from pipeline.cli.options import (
    MAPPING_EPILOG,
    add_mapping_arguments,
    add_payload_argument,
    add_robot_argument,
    add_window_argument,
    mapping_from_args,
    robot_from_args,
)
from pipeline.errors import UsageError

EPILOG = """examples:
  swaylab export walk.mcap -o walk_estimate.mcap
  swaylab export walk.bag -o walk.mcap --springs springs.toml --payload 120
  swaylab export walk_ros2/ -o walk.mcap --overwrite
  swaylab export quad.mcap -o quad_estimate.mcap --robot quadruped.toml

In Foxglove or PlotJuggler, plot e.g. /swaylab/contact_force/leg1 wrench.force.z,
/swaylab/torque_ratio/estimated effort[2] beside /joint_states effort[2], or
/swaylab/max_torque_ratio data[0] and data[1] (estimated, measured). /swaylab/moves holds one
JSON text per move. Estimate messages carry the log time of their joint-state message.
"""


def register(subparsers: Any) -> None:
    """Add the ``export`` subcommand."""
    p = subparsers.add_parser(
        "export", help="write a log and its estimate (forces, torque ratios, pose) as MCAP",
        description="Estimate a log and write one MCAP holding the log's own messages and the "
                    "estimate as ROS 2 topics (standard message types, definitions embedded), "
                    "one message per joint-state sample.",
        epilog=EPILOG + "\n" + MAPPING_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("log", type=Path, help="MCAP file, ROS 1 bag or ROS 2 bag directory")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUT.mcap",
                   help="the MCAP to write")
    p.add_argument("--springs", type=Path, metavar="FILE",
                   help="springs file (TOML of `swaylab calibrate`, or JSON); default: the "
                        "estimate stage's default tires")
    add_payload_argument(p, "payload on the chassis, kg (default 0)")
    add_window_argument(p)
    p.add_argument("--overwrite", action="store_true", help="replace an earlier export")
    add_robot_argument(p)
    add_mapping_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Execute ``swaylab export``; returns the exit code."""
    from pipeline.export.write import EXPORT
    from pipeline.fileio.outputs import check_output_file

    if args.output.suffix.lower() != ".mcap":
        raise UsageError(f"-o {args.output}: the output must be an .mcap file")
    robot = robot_from_args(args)  # a bad robot file: one line, before anything is written
    mapping = mapping_from_args(args, robot)
    check_output_file(args.output, kind="mcap", what=EXPORT, overwrite=args.overwrite,
                      inputs=[args.log])  # before the estimate stack is imported

    from pipeline.cli.progress import Progress
    from pipeline.export import export_mcap

    springs, source = None, ""
    notes: tuple[str, ...] = ()
    if args.springs is not None:
        from pipeline.fileio.springs_file import read_springs_file

        sf = read_springs_file(args.springs, robot.n_legs, robot=robot)
        springs, source, notes = sf.springs, str(args.springs), sf.warnings
    bar = Progress(0, f"export {args.log.name}")
    with bar:
        result = export_mcap(args.log, args.output, mapping=mapping,
                             springs=springs, springs_source=source,
                             payload_kg=args.payload, overwrite=args.overwrite, robot=robot,
                             progress=lambda done, total: bar.set(done, total),
                             window_s=args.window_s)
    print(f"{result.path}: {len(result.raw_topics)} log topics and "
          f"{len(result.estimate_topics)} estimate topics, {result.messages} messages, "
          f"{result.samples} samples")
    for line in (*notes, *result.warnings):
        print(f"  warning: {line}")
    return 0
