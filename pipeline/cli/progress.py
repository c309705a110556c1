"""A tiny progress printer for long commands (no tqdm dependency).

In: a total (0 if unknown) and increments. Out: a bar on ``stream`` (stderr by default),
redrawn at most 10 times a second when the stream is a TTY; when it is not (a pipe, a log
file, a test), nothing is printed until :meth:`Progress.close`, which prints one final line.
Used as a context manager, a clean exit closes (final line) and an exception abandons the bar
(no final line, so a failing command's error stays the one line on stderr).

Rates are shown once there is something to measure (at least :data:`MIN_RATE_S` of work and
one unit done): with k/M prefixes from 1000 units/s ("3.1 k msgs/s"), and below one unit per
second as the time per unit ("12.4 s per log"), never as "0 /s" or as the absurd rate of
work that took no time.
"""

from __future__ import annotations

import sys
import time
from types import TracebackType
from typing import TextIO

MIN_RATE_S = 0.5
"""Elapsed time below which no rate is shown (instant work has no meaningful rate)."""


def rate_text(done: int, elapsed_s: float, unit: str) -> str:
    """The rate of ``done`` units in ``elapsed_s`` (module docstring); "" when too early."""
    if done <= 0 or elapsed_s < MIN_RATE_S:
        return ""
    rate = done / elapsed_s
    if rate < 1.0:
        one = (unit[:-1] if unit.endswith("s") else unit) or "item"
        return f"{elapsed_s / done:.1f} s per {one}"
    for factor, prefix in ((1e6, "M"), (1e3, "k")):
        if rate >= factor:
            return f"{rate / factor:.1f} {prefix} {unit}/s".replace("  ", " ")
    return f"{rate:.0f} {unit}/s".replace("  ", " ")


class Progress:
    """``Progress(total, desc)``; call :meth:`update` with increments, then :meth:`close`."""

    def __init__(self, total: int, desc: str, stream: TextIO | None = None,
                 unit: str = "msgs") -> None:
        self.total = max(int(total), 0)
        self.desc = desc
        self.unit = unit
        self.stream = stream if stream is not None else sys.stderr
        self.done = 0
        self.start = time.monotonic()
        self._last_draw = 0.0
        self._closed = False
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty()) if callable(isatty) else False

    def update(self, n: int = 1) -> None:
        """Advance by ``n`` units."""
        self.done += int(n)
        now = time.monotonic()
        if self.tty and now - self._last_draw >= 0.1:
            self._last_draw = now
            self.stream.write("\r" + self._line(now))
            self.stream.flush()

    def set(self, done: int, total: int | None = None) -> None:
        """Set absolute progress (and the total, when it becomes known)."""
        if total:
            self.total = int(total)
        self.update(int(done) - self.done)

    def _line(self, now: float) -> str:
        rate = rate_text(self.done, now - self.start, self.unit)
        unit = f" {self.unit}" if self.unit else ""
        if self.total:
            frac = min(self.done / self.total, 1.0)
            bar = "#" * int(frac * 30)
            return (f"{self.desc}: [{bar:<30}] {self.done}/{self.total}{unit} "
                    f"({100 * frac:3.0f}%{', ' + rate if rate else ''})")
        return f"{self.desc}: {self.done}{unit}" + (f" ({rate})" if rate else "")

    def close(self) -> None:
        """Print the final line (always, TTY or not)."""
        if self._closed:
            return
        self._closed = True
        line = self._line(time.monotonic()) + f" in {time.monotonic() - self.start:.1f} s"
        self.stream.write(("\r" if self.tty else "") + line + "\n")
        self.stream.flush()

    def abandon(self) -> None:
        """Stop without a final line (the command failed; its error is the one line)."""
        if self._closed:
            return
        self._closed = True
        if self.tty and self._last_draw:
            self.stream.write("\n")
            self.stream.flush()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abandon()
