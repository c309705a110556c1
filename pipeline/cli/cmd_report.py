"""``swaylab report DIR``: rebuild ``report.html`` and ``report.pdf`` from ``DIR/results.json``.

In: a directory written by ``swaylab run``. Out: its HTML and PDF, re-rendered from
``results.json`` alone (:func:`reports.write.rebuild_report`) and replaced atomically.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from pipeline.cli.options import ROBOT_HELP, robot_path

EXAMPLES = """examples:
  swaylab report swaylab-out       re-render swaylab-out/report.html and report.pdf
  swaylab report out --robot quad.toml   the same, refused unless out/results.json was made
                                   for the robot of quad.toml
"""


def register(subparsers: Any) -> None:
    """Add the ``report`` subcommand."""
    p = subparsers.add_parser(
        "report", help="rebuild the HTML and PDF report from results.json",
        description="Re-render DIR/report.html and DIR/report.pdf from DIR/results.json "
        "(nothing else is read).", epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("directory", type=Path, metavar="DIR", help="a swaylab run output")
    p.add_argument("--robot", type=robot_path, default=None, metavar="FILE",
                   help=ROBOT_HELP.replace("(default: the shipped ATHLETE)",
                                           "(checked: DIR's results must be of this robot)"))
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Rebuild and say what was written."""
    from reports.schema import load_results
    from reports.write import check_report_dir, rebuild_report

    directory = check_report_dir(args.directory)  # both before the renderers are imported
    doc = load_results(directory)
    if args.robot is not None:
        check_robot(doc, args, directory)
    paths = rebuild_report(directory, doc)
    print(f"wrote {', '.join(str(p) for p in paths)}")
    return 0


def check_robot(doc: dict[str, Any], args: argparse.Namespace, directory: Path) -> None:
    """``--robot``'s robot is the one ``doc`` (DIR's results.json) records (a version 2
    document records none: it was made for the shipped ATHLETE); else a one-line error."""
    from pipeline.cli.options import robot_from_args
    from pipeline.robot.identity import same_robot
    from reports.errors import RobotMismatchError

    robot = robot_from_args(args)
    recorded = doc.get("robot")
    if not same_robot(recorded, robot):
        theirs = (f"{recorded.get('name')} ({recorded.get('n_legs')} legs, robot file "
                  f"{recorded.get('robot_file')})" if recorded else "the shipped ATHLETE")
        raise RobotMismatchError(
            f"{directory / 'results.json'} was made for {theirs}, not for {robot.name} of "
            f"--robot {args.robot} ({robot.n_legs} legs); give the robot file the run used, or "
            f"rerun swaylab run --robot {args.robot}")
