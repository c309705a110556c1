"""Command-line options several commands share, validated in one place.

In: an argparse parser. Out: the option added with its parse-time check, so a bad value is a
usage error (one line, exit 2) before any work, the same in every command.
"""

from __future__ import annotations

import argparse
import math

MAX_PAYLOAD_KG = 1.0e5
"""Largest payload accepted, kg (far beyond any walking robot; keeps the statics finite)."""


def _number(text: str, unit: str) -> float:
    """``text`` as a float; ArgumentTypeError when it is not a number (in ``unit``)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number ({unit})") from None


def payload_kg(text: str) -> float:
    """argparse type of ``--payload``: a finite mass in 0 .. MAX_PAYLOAD_KG kg."""
    value = _number(text, "kg")
    if not (math.isfinite(value) and 0.0 <= value <= MAX_PAYLOAD_KG):
        raise argparse.ArgumentTypeError(
            f"{text}: must be a finite mass in 0..{MAX_PAYLOAD_KG:g} kg")
    return value


def add_payload_argument(parser: argparse.ArgumentParser | argparse._ArgumentGroup,
                         help_text: str = "payload at the chassis centre of mass, kg "
                                          "(default 0)") -> None:
    """Add ``--payload KG`` (default 0), checked by :func:`payload_kg`."""
    parser.add_argument("--payload", type=payload_kg, default=0.0, metavar="KG", help=help_text)


MIN_WINDOW_S = 1.0
"""Shortest estimate window, s (each window is estimated with 30 s of context either side)."""


def window_s(text: str) -> float:
    """argparse type of ``--window-s``: a finite length of at least MIN_WINDOW_S seconds."""
    value = _number(text, "s")
    if not (math.isfinite(value) and value >= MIN_WINDOW_S):
        raise argparse.ArgumentTypeError(
            f"{text}: must be a finite length of at least {MIN_WINDOW_S:g} s")
    return value


def add_window_argument(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """Add ``--window-s S`` (default 300), the estimate's window, checked by :func:`window_s`."""
    parser.add_argument("--window-s", type=window_s, default=300.0, metavar="S",
                        help="estimate the log in windows of S seconds (default 300; memory "
                             "grows with it; each window sees 30 s of context either side)")
