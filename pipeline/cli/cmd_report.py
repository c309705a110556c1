"""``swaylab report DIR``: rebuild ``report.html`` and ``report.pdf`` from ``DIR/results.json``.

In: a directory written by ``swaylab run``. Out: its HTML and PDF, re-rendered from
``results.json`` alone (:func:`reports.write.rebuild_report`) and replaced atomically.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

EXAMPLES = """examples:
  swaylab report swaylab-out       re-render swaylab-out/report.html and report.pdf
"""


def register(subparsers: Any) -> None:
    """Add the ``report`` subcommand."""
    p = subparsers.add_parser(
        "report", help="rebuild the HTML and PDF report from results.json",
        description="Re-render DIR/report.html and DIR/report.pdf from DIR/results.json "
        "(nothing else is read).", epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("directory", type=Path, metavar="DIR", help="a swaylab run output")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Rebuild and say what was written."""
    from reports.schema import load_results
    from reports.write import check_report_dir, rebuild_report

    directory = check_report_dir(args.directory)  # both before the renderers are imported
    paths = rebuild_report(directory, load_results(directory))
    print(f"wrote {', '.join(str(p) for p in paths)}")
    return 0
