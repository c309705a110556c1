"""Command-line options several commands share, validated in one place.

In: an argparse parser. Out: the option added with its parse-time check, so a bad value is a
usage error (one line, exit 2) before any work, the same in every command. And for the parsed
arguments of any command, :func:`check_command_paths`: its inputs are files, never its outputs.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

MAX_PAYLOAD_KG = 1.0e5
"""Largest payload accepted, kg (far beyond any walking robot; keeps the statics finite)."""


def payload_kg(text: str) -> float:
    """argparse type of ``--payload``: a finite mass in 0 .. MAX_PAYLOAD_KG kg."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number (kg)") from None
    if not (math.isfinite(value) and 0.0 <= value <= MAX_PAYLOAD_KG):
        raise argparse.ArgumentTypeError(
            f"{text}: must be a finite mass in 0..{MAX_PAYLOAD_KG:g} kg")
    return value


def add_payload_argument(parser: argparse.ArgumentParser | argparse._ArgumentGroup,
                         help_text: str = "payload at the chassis centre of mass, kg "
                                          "(default 0)") -> None:
    """Add ``--payload KG`` (default 0), checked by :func:`payload_kg`."""
    parser.add_argument("--payload", type=payload_kg, default=0.0, metavar="KG", help=help_text)


INPUT_OPTIONS: dict[str, str] = {
    "log": "log", "logs": "log", "calibration": "--calibration", "reference": "--reference",
    "sway": "--sway", "springs": "--springs", "rig": "--rig", "mapping": "--mapping",
    "robot": "--robot", "msg": "--msg",
}
"""Parsed arguments that name a file a command reads -> how the command line calls it."""

LOG_OPTIONS = ("log", "--calibration", "--reference", "--sway")
"""Inputs that may be a directory (a ROS 2 bag), into which nothing may be written."""

OUTPUT_OPTIONS: dict[str, str] = {"output": "-o", "report": "--report"}
"""Parsed arguments that name a file or directory a command writes."""


def _paths(value: object, attr: str) -> list[Path]:
    items = value if isinstance(value, list) else [value]
    out = []
    for item in items:
        if item is None:
            continue
        text = str(item)
        if attr == "msg":
            text = text.partition("=")[2]
        if attr == "logs" and any(c in text for c in "*?["):
            continue  # a glob: batch keeps only what looks like a log
        if text:
            out.append(Path(text))
    return out


def command_inputs(args: argparse.Namespace) -> list[tuple[str, Path]]:
    """(option, path) of every file ``args`` names for reading."""
    return [(flag, p) for attr, flag in INPUT_OPTIONS.items()
            for p in _paths(getattr(args, attr, None), attr)]


def _is_dir(p: Path) -> bool:
    try:
        return p.is_dir()
    except OSError:  # a name too long, ...: the output check says what is wrong
        return False


def check_command_paths(args: argparse.Namespace) -> None:
    """Before any work: every input is a regular file or a directory (a FIFO or a device is
    refused at once, :func:`pipeline.fileio.inputs.check_input_path`), and no output is an
    input, lies inside an input directory (a ROS 2 bag) or holds an input.

    Raises:
        InputFileError: an input that is not a file or a directory.
        OutputError: an output that would replace, or be written into, an input.
    """
    from pipeline.errors import OutputError
    from pipeline.fileio.inputs import check_input_path
    from pipeline.fileio.outputs import inside, same_file

    inputs = command_inputs(args)
    for flag, path in inputs:
        check_input_path(path, flag)
    for attr, oflag in OUTPUT_OPTIONS.items():
        value = getattr(args, attr, None)
        if value is None:
            continue
        out = Path(str(value))
        for flag, path in inputs:
            if same_file(out, path):
                why = "is an input of this command"
            elif flag in LOG_OPTIONS and _is_dir(path) and inside(out, path):
                why = "is an input of this command: it lies inside the log directory"
            elif _is_dir(out) and inside(path, out):
                why = "holds an input of this command"
            else:
                continue
            raise OutputError(f"{oflag} {out} {why} ({flag} {path}); an input is never an "
                              "output: choose another output")
