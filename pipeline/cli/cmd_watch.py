"""``swaylab watch LOG``: follow a log while the recorder writes it; alarms as joints load up.

In: command-line arguments (the log or, with ``--follow-dir``, the directory the recorder
writes into; robot, springs, payload, warn / fail ratios, ``--jsonl``, ``--idle-s``, ``-o``
and the topic mapping). Out: the live line and alarm lines on stderr, with ``--jsonl`` JSON
lines on stdout (:mod:`pipeline.live.lines`), and with ``-o DIR`` the estimate files of
everything read (:mod:`pipeline.live.final`). Exit 0 when the recording stopped or was
closed, 130 after Ctrl-C (the outputs written all the same), 1 on bad input. The work is
:func:`pipeline.live.session.watch`; this module only parses, calls and prints.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from pipeline.cli.options import (
    MAPPING_EPILOG,
    add_mapping_arguments,
    add_payload_argument,
    add_robot_argument,
    mapping_from_args,
    robot_from_args,
)
from pipeline.errors import UsageError

EXAMPLES = """examples:
  swaylab watch walk.mcap                          follow a recording; alarms on stderr
  swaylab watch walk.mcap --jsonl > alarms.jsonl   alarms and a status line a second as JSON
  swaylab watch bag_dir/ --springs springs.toml --payload 120 -o out/walk
  swaylab watch --follow-dir recordings/ -o out/day2   the newest log, then each new one
  swaylab watch quad.mcap --robot quadruped.toml --warn 0.8 --fail 0.95

JSON lines (stdout, --jsonl): {"t": <header stamp, s>, "level": "warn"|"fail"|"status",
  "joint": <name or null>, "ratio": <fraction of tau_max or null>, "emitted_unix_s": <s>}
It ends after --idle-s seconds without growth, when the recorder closes the log (not with
--follow-dir), or at Ctrl-C (exit 130; the -o outputs hold every sample read).
"""


def _ratio(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number (a fraction of tau_max, "
                                         "e.g. 0.9)") from None
    if not (math.isfinite(value) and 0.0 < value <= 10.0):
        raise argparse.ArgumentTypeError(f"{text}: give a fraction of tau_max in (0, 10], "
                                         "e.g. 0.9 for 90 %")
    return value


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"{text}: give a positive, finite number of seconds")
    return value


def register(subparsers: Any) -> None:
    """Add the ``watch`` subcommand."""
    parser = subparsers.add_parser(
        "watch", help="follow a log as it is recorded: live torque ratios and alarms",
        description="Follow a log while the recorder writes it (an MCAP file growing chunk by "
                    "chunk, or a ROS 2 bag directory with mcap storage), estimate the joint "
                    "torque ratios of the new samples as they arrive (thesis ch. 7) and raise "
                    "an alarm when a joint crosses the warn or fail ratio.",
        epilog=EXAMPLES + "\n" + MAPPING_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("log", type=Path,
                        help="MCAP file or ROS 2 bag directory being recorded (with "
                             "--follow-dir: the directory the recorder writes logs into)")
    add_robot_argument(parser)
    parser.add_argument("--springs", type=Path, metavar="FILE",
                        help="springs file (TOML, docs/formats.md); default: the robot "
                             "file's [defaults] k_zz, else 4 kgf/mm on every foot")
    add_payload_argument(parser)
    parser.add_argument("--warn", type=_ratio, default=0.9, metavar="RATIO",
                        help="warn when a joint reaches this fraction of tau_max (default 0.9)")
    parser.add_argument("--fail", type=_ratio, default=1.0, metavar="RATIO",
                        help="fail alarm at this fraction of tau_max (default 1.0)")
    parser.add_argument("--jsonl", action="store_true",
                        help="alarms and a status line a second as JSON lines on stdout")
    parser.add_argument("--idle-s", type=_seconds, default=10.0, metavar="S",
                        help="end after S seconds without growth (default 10)")
    parser.add_argument("--follow-dir", action="store_true",
                        help="LOG is a directory: follow its newest log and switch when the "
                             "recorder starts a new one")
    parser.add_argument("-o", "--output", type=Path, metavar="DIR",
                        help="at the end, write the estimate files of everything read here "
                             "(with --follow-dir: DIR/NAME per log)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an earlier swaylab estimate output in DIR")
    add_mapping_arguments(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Follow, print, write; 0 at the end of the recording, 130 after Ctrl-C."""
    import sys

    from pipeline.live.lines import Console
    from pipeline.live.session import WatchSettings, watch

    if args.fail < args.warn:
        raise UsageError(f"--fail {args.fail:g} is below --warn {args.warn:g}; the fail ratio "
                         "must be at least the warn ratio")
    if args.follow_dir and not args.log.is_dir():
        raise UsageError(f"--follow-dir: {args.log} is not a directory; give the directory "
                         "the recorder writes its logs into")
    if not args.follow_dir and not args.log.exists():
        raise UsageError(f"{args.log} does not exist; start swaylab watch once the recorder "
                         "has created it, or watch the directory it writes into with "
                         "--follow-dir")
    robot = robot_from_args(args)  # a bad robot file: one line, before anything is read
    mapping = mapping_from_args(args, robot)
    springs, source, notes = _springs(args, robot)
    if args.output is not None and not args.follow_dir:
        _output_dir(args, args.output).check()  # refuse a bad target before any work
    elif args.output is not None and args.output.exists() and not args.output.is_dir():
        raise UsageError(f"-o {args.output} exists and is not a directory; with --follow-dir "
                         "-o names the directory that receives one estimate directory per log")
    settings = WatchSettings(log=args.log, robot=robot, mapping=mapping, springs=springs,
                             payload_kg=args.payload, warn=args.warn, fail=args.fail,
                             idle_s=args.idle_s, follow_dir=args.follow_dir)
    console = Console(sys.stderr, sys.stdout, jsonl=args.jsonl, tty=sys.stderr.isatty(),
                      thresholds={"warn": args.warn, "fail": args.fail})
    for note in notes:
        console.note(f"warning: {note}")
    console.note(f"watching {args.log} ({robot.name}, warn {100 * args.warn:g} %, fail "
                 f"{100 * args.fail:g} %; ends after {args.idle_s:g} s without growth)")
    result = watch(settings, console)
    console.note(result.reason)
    for sess in result.sessions:
        peak, joint, t = sess.peak
        what = (f"peak {100 * peak:.1f} % ({joint}) at t {t:.2f} s" if joint is not None
                else "no estimated sample")
        console.note(f"{sess.path}: {sess.samples.taken} samples read, {what}, "
                     f"{sess.alarms} alarms")
    if args.output is not None:
        _write_outputs(args, result.sessions, robot, mapping, springs, source, console)
    return 130 if result.interrupted else 0


def _springs(args: argparse.Namespace, robot: Any) -> tuple[Any, str | None, tuple[str, ...]]:
    """(springs, their source, the springs file's warnings) from ``--springs``; without it
    (None, None, ()): the estimator's default (the robot file's ``[defaults] k_zz``, else
    4 kgf/mm), as ``swaylab estimate``."""
    if args.springs is None:
        return None, None, ()
    from pipeline.fileio.springs_file import read_springs_file

    sf = read_springs_file(args.springs, robot.n_legs, robot=robot)
    return sf.springs, str(args.springs), tuple(sf.warnings)


def _output_dir(args: argparse.Namespace, target: Path) -> Any:
    from pipeline.fileio.outputs import OutputDir

    return OutputDir(target, command="estimate", overwrite=args.overwrite, inputs=[args.log],
                     settings={"springs": str(args.springs), "payload_kg": args.payload})


def _write_outputs(args: argparse.Namespace, sessions: list[Any], robot: Any, mapping: Any,
                   springs: Any, source: str | None, console: Any) -> None:
    """The estimate files of every session with samples (module docstring)."""
    from pipeline.live.final import final_estimate

    if args.follow_dir:
        args.output.mkdir(parents=True, exist_ok=True)
    for sess in sessions:
        if sess.samples.taken == 0:
            continue
        if sess.replaced:
            console.note(f"{sess.path} was replaced under the watcher: its estimate is not "
                         "written")
            continue
        name = sess.path.stem if sess.path.is_file() else sess.path.name
        target = args.output / name if args.follow_dir else args.output
        with _output_dir(args, target) as out:
            final_estimate(sess.path, sess.consumed, sess.follower.finished, robot, out.path,
                           mapping=mapping, springs=springs, springs_source=source,
                           payload_kg=args.payload)
        console.note(f"wrote {target} (estimate.npz, estimate.parquet, moves.csv, "
                     "footfalls.csv, estimate.json)")
