"""Entry point of the ``swaylab`` console script.

In: ``sys.argv``. Out: an exit code. Known errors (:class:`pipeline.errors.SwaylabError`)
become one line on stderr and exit 1 (2 for usage errors); anything else too, unless
``--debug`` is given, in which case the traceback is shown.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from pipeline import __version__
from pipeline.errors import SwaylabError

COMMANDS: tuple[str, ...] = (
    "pose",
    "predict",
    "simulate",
    "inspect",
    "ingest",
    "estimate",
    "calibrate",
    "report",
    "run",
    "batch",
    "export",
)
"""Subcommand modules ``pipeline.cli.cmd_<name>``, in the order ``--help`` lists them.
A name whose module does not exist yet is skipped."""

EPILOG = """examples:
  swaylab pose                      statics of ATHLETE's standard driving pose
  swaylab predict -o out/predict    predicted torque cost of the reference and optimised gaits
  swaylab inspect LOG.mcap          what a log holds and what the default mapping finds
  swaylab COMMAND --help            the options of one command
"""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        """Usage errors: one line on stderr, exit code 2."""
        sys.stderr.write(f"swaylab: error: {message} (see --help)\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every available subcommand registered."""
    parser = _Parser(
        prog="swaylab",
        description=(
            "Telemetry analysis and calibration for statically-stable walking robots "
            "(default robot: NASA/JPL ATHLETE)."
        ),
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"swaylab {__version__}")
    parser.add_argument(
        "--debug", action="store_true", help="show the full traceback of any error"
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"pipeline.cli.cmd_{name}")
        except ModuleNotFoundError as err:
            if err.name == f"pipeline.cli.cmd_{name}":
                continue
            raise
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the process exit code."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args_list
    try:
        parser = build_parser()
        args = parser.parse_args(args_list)
        if getattr(args, "func", None) is None:
            parser.print_help(sys.stderr)
            return 2
        return int(args.func(args))
    except SwaylabError as err:
        if debug:
            raise
        sys.stderr.write(f"swaylab: error: {err}\n")
        return err.exit_code
    except KeyboardInterrupt:
        sys.stderr.write("swaylab: interrupted\n")
        return 130
    except Exception as err:  # unknown failure: one line unless --debug
        if debug:
            raise
        sys.stderr.write(
            f"swaylab: internal error: {type(err).__name__}: {err} "
            "(rerun with --debug for the traceback)\n"
        )
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
