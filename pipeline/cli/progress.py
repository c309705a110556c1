"""A tiny progress printer for long commands (no tqdm dependency).

In: a total (0 if unknown) and increments. Out: a bar on ``stream`` (stderr by default),
redrawn at most 10 times a second when the stream is a TTY; when it is not (a pipe, a log
file, a test), nothing is printed until :meth:`Progress.close`, which prints one final line.
Used as a context manager, a clean exit closes (final line) and an exception abandons the bar
(no final line, so a failing command's error stays the one line on stderr).
"""

from __future__ import annotations

import sys
import time
from types import TracebackType
from typing import TextIO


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
        elapsed = max(now - self.start, 1e-9)
        rate = self.done / elapsed
        if self.total:
            frac = min(self.done / self.total, 1.0)
            bar = "#" * int(frac * 30)
            return (f"{self.desc}: [{bar:<30}] {self.done}/{self.total} {self.unit} "
                    f"({100 * frac:3.0f}%, {rate:,.0f} {self.unit}/s)")
        return f"{self.desc}: {self.done} {self.unit} ({rate:,.0f} {self.unit}/s)"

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
