"""``swaylab inspect LOG [--json]``: what a log holds and what the topic mapping finds.

In: command-line arguments. Out: a table (or JSON with ``--json``) on stdout: topics, types,
counts, rates, time span, gaps, the mapping's roles found / missing, damage found.
The work is :func:`pipeline.ingest.inspect.inspect_log`.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from pipeline.cli.options import (
    add_mapping_arguments,
    add_robot_argument,
    mapping_from_args,
    robot_from_args,
)

EXAMPLES = """examples:
  swaylab inspect walk.mcap
  swaylab inspect walk_bag/ --json > walk.json
  swaylab inspect walk.bag --joint-states /athlete/joints
  swaylab inspect quad.mcap --robot quadruped.toml   the mapping as that robot's logs are read
"""


def register(subparsers: Any) -> None:
    """Add the ``inspect`` subcommand."""
    parser = subparsers.add_parser(
        "inspect", help="list a log's topics and what the topic mapping finds",
        description="Show the topics, message types, counts, rates, time span and gaps of a "
                    "log, which mapped roles were found and which are missing.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("log", type=Path, help="MCAP file, .bag file or ROS 2 bag directory")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_robot_argument(parser)
    add_mapping_arguments(parser, joints=False)
    parser.set_defaults(func=run)


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def render(info: dict[str, Any]) -> str:
    """The human-readable report."""
    lines = [f"{info['source']}: {info['format']}"]
    span = info["time_span_s"]
    if span:
        lines.append(f"time span: {span[0]:.3f} – {span[1]:.3f} s ({span[1] - span[0]:.3f} s)")
    lines.append(f"{'topic':<40} {'type':<40} {'count':>8} {'rate Hz':>9} {'gaps':>5}")
    for t in info["topics"]:
        lines.append(f"{t['topic']:<40} {t['type'] or '?':<40} {t['count']:>8} "
                     f"{_fmt(t['rate_hz'], '.2f'):>9} {t.get('gap_count', 0):>5}")
    lines.append("mapping:")
    for role, m in info["mapping"].items():
        state = f"found ({m['type']}, {m['count']} msgs)" if m["found"] else "MISSING"
        if m.get("type_problem"):
            state = f"WRONG TYPE ({m['type_problem']})"
        lines.append(f"  {role:<17} {m['topic'] or '(disabled)':<40} {state}")
    for note in info.get("notes", []):
        lines.append(f"note: {note}")
    for problem in info["problems"]:
        lines.append(f"problem: {problem}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Print the report; 0 on success."""
    from pipeline.cli.progress import Progress
    from pipeline.ingest.inspect import inspect_log

    mapping = mapping_from_args(args, robot_from_args(args))
    bar = Progress(0, f"inspect {args.log.name}")
    with bar:
        info = inspect_log(args.log, mapping, progress=lambda d, t: bar.set(d, t))
    print(json.dumps(info, indent=1) if args.json else render(info))
    return 0
