"""Entry point of the ``swaylab`` console script.

In: ``sys.argv``. Out: an exit code. Known errors (:class:`pipeline.errors.SwaylabError`)
become one line on stderr and exit 1 (2 for usage errors); anything else too, unless
``--debug`` is given (before or after the command name: ``swaylab --debug run ...`` and
``swaylab run --debug ...`` alike), in which case the traceback is shown. Ctrl-C exits 130; SIGTERM
unwinds like it (temporaries removed, :mod:`pipeline.fileio.outputs`) and exits 143.

Start-up: the command table below names every subcommand with its one-line summary (as pip's
command registry does), so ``swaylab --help`` imports no subcommand module, and ``swaylab
COMMAND ...`` imports only ``pipeline.cli.cmd_<COMMAND>``. Command modules import only light
modules at top level (argparse, pathlib, :mod:`pipeline.errors`); numpy, scipy, pandas,
Pinocchio, matplotlib, mcap and rosbags are imported inside their ``run`` functions.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.util
import os
import sys
from collections.abc import Sequence

from pipeline.errors import SwaylabError

COMMANDS: dict[str, str] = {
    "pose": "statics of the standard driving pose (forces, sag, torque ratios)",
    "predict": "predicted torque cost of the reference and optimised gaits",
    "simulate": "simulate a walking test or calibration run: a field log plus its ground truth",
    "inspect": "list a log's topics and what the topic mapping finds",
    "ingest": "read a field log into aligned telemetry (Parquet/CSV/NPZ)",
    "estimate": "body pose, contact forces and joint torques from a field log",
    "calibrate": "fit the tire spring constants from a calibration run",
    "report": "rebuild the HTML and PDF report of a results directory",
    "run": "the main job: field logs -> calibration, estimates, predictions, report",
    "batch": "many logs through ingest and estimate, on a local or remote Dask cluster",
    "export": "a log plus its estimate as MCAP topics for Foxglove or PlotJuggler",
    "watch": "follow a log as it is recorded: live torque ratios and alarms",
}
"""Subcommand -> one-line summary, in the order ``--help`` lists them. Each lives in module
``pipeline.cli.cmd_<name>`` (``register(subparsers)``, ``run(args) -> int``); a name whose
module does not exist in this installation is not offered."""

EPILOG = """examples:
  swaylab pose                      statics of ATHLETE's standard driving pose
  swaylab predict -o out/predict    predicted torque cost of the reference and optimised gaits
  swaylab inspect LOG.mcap          what a log holds and what the default mapping finds
  swaylab ingest LOG.mcap -o t.npz  the log as aligned telemetry
  swaylab pose --robot quad.toml    any command, for the robot of a robot file
                                    (docs/formats.md; default: the shipped ATHLETE)
  swaylab COMMAND --help            the options of one command
"""


class _Parser(argparse.ArgumentParser):
    command: str | None = None
    """The subcommand being parsed (the top-level parser reports its unknown options)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        """Usage errors: one line on stderr (``swaylab: error: ...`` like every error), exit 2."""
        prog = f"swaylab {self.command}" if self.command else self.prog
        sys.stderr.write(f"swaylab: error: {message} (see {prog} --help)\n")
        raise SystemExit(2)


class _VersionAction(argparse.Action):
    """``--version``: the installed version, looked up only when asked for."""

    def __init__(self, option_strings: list[str], dest: str = argparse.SUPPRESS,
                 default: str = argparse.SUPPRESS, help: str | None = None) -> None:
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: object, option_string: str | None = None) -> None:
        from pipeline import __version__

        sys.stdout.write(f"swaylab {__version__}\n")
        parser.exit()


def available_commands() -> list[str]:
    """The names of :data:`COMMANDS` whose module exists (found without importing it)."""
    return [name for name in COMMANDS
            if importlib.util.find_spec(f"pipeline.cli.cmd_{name}") is not None]


def requested_command(argv: Sequence[str]) -> str | None:
    """The subcommand named in ``argv`` (the first argument not starting with '-'), if any."""
    for arg in argv:
        if arg == "--":
            return None
        if not arg.startswith("-"):
            return arg
    return None


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The top-level parser; ``command``'s module registers its full parser, every other
    command is listed by name and summary only (its module is not imported)."""
    parser = _Parser(
        prog="swaylab",
        description=(
            "Telemetry analysis and calibration for statically-stable walking robots "
            "(default robot: NASA/JPL ATHLETE)."
        ),
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    if command in COMMANDS:
        parser.command = command
    parser.add_argument("--version", action=_VersionAction, help="print the version and exit")
    parser.add_argument(
        "--debug", action="store_true", help="show the full traceback of any error"
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in available_commands():
        if name == command:
            importlib.import_module(f"pipeline.cli.cmd_{name}").register(subparsers)
            subparsers.choices[name].add_argument(  # also after the command name
                "--debug", action="store_true", default=argparse.SUPPRESS,
                help="show the full traceback of any error")
        else:
            subparsers.add_parser(name, help=COMMANDS[name], add_help=False)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the process exit code."""
    from pipeline.fileio.outputs import Terminated, install_signal_handlers

    args_list = list(sys.argv[1:] if argv is None else argv)
    ends = args_list.index("--") if "--" in args_list else len(args_list)
    debug = "--debug" in args_list[:ends]
    install_signal_handlers()  # SIGTERM unwinds: every temporary output is removed
    try:
        parser = build_parser(requested_command(args_list))
        try:
            args = parser.parse_args(args_list)
        except SystemExit as done:  # --help, --version (0) or a usage error (2)
            sys.stdout.flush()  # inside the try: a closed pipe is caught below
            return done.code if isinstance(done.code, int) else 0
        if getattr(args, "func", None) is None:
            parser.print_help(sys.stderr)
            return 2
        from pipeline.cli.options import check_command_paths

        check_command_paths(args)  # inputs are files and never outputs, before any work
        code = int(args.func(args))
        sys.stdout.flush()
        return code
    except SwaylabError as err:
        if debug:
            raise
        sys.stderr.write(f"swaylab: error: {err}\n")
        return err.exit_code
    except KeyboardInterrupt:
        sys.stderr.write("swaylab: interrupted\n")
        return 130
    except Terminated:
        sys.stderr.write("swaylab: terminated (SIGTERM); partial outputs removed\n")
        return Terminated.exit_code
    except BrokenPipeError:  # stdout closed early (``swaylab inspect LOG | head``): not an error
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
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
