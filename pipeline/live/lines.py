"""What ``swaylab watch`` prints: the live line and alarm lines on stderr, JSON lines on stdout.

In: the newest estimated sample (:class:`Latest`), alarms (:class:`~pipeline.live.alarms.Alarm`)
and wall-clock times. Out: text on the two streams given to :class:`Console`.

- stderr, the live line: ``t 12.34 s | max 93.2 % leg5_knee_pitch | loaded 1 2 3 4 6``
  (log time: the joint-state header stamp, s since the log's first sample; the max torque
  ratio over the loaded legs and its joint; the loaded feet by leg number), rewritten in
  place (carriage return) when stderr is a terminal, else one line per second;
- stderr, an alarm line per crossing: ``swaylab watch: WARN at t 12.34 s (stamp
  1700000012.340): leg5_knee_pitch at 90.3 % of tau_max (warn 90 %)``, with ``(late: ...)``
  when the alarm came from a revised estimate of an earlier sample (a plant's start);
- stdout with ``--jsonl``, one JSON object per line, exactly the keys
  ``{"t": <header stamp, s>, "level": "warn" | "fail" | "status", "joint": <name or null>,
  "ratio": <fraction of tau_max or null>, "emitted_unix_s": <wall time it was written, s>}``:
  one per alarm, and a status line once a second (the newest sample's max joint and ratio).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import IO

import numpy as np

from pipeline.live.alarms import Alarm

STATUS_EVERY_S = 1.0
"""Wall seconds between status lines (JSON) and live lines on a stream that is no terminal."""
TTY_EVERY_S = 0.1
"""Wall seconds between rewrites of the live line on a terminal."""


@dataclass(frozen=True)
class Latest:
    """The newest estimated sample: t s (header stamp), max ratio (NaN: none), its joint
    (None), loaded feet (L,) bool, t0 s: the log's first sample (the text's time origin)."""

    t: float
    max_ratio: float
    joint: str | None
    loaded: np.ndarray
    t0: float = 0.0


def json_line(t: float, level: str, joint: str | None, ratio: float | None,
              emitted_unix_s: float) -> str:
    """One JSON line (module docstring); NaN ratios become null."""
    r = None if ratio is None or not math.isfinite(ratio) else float(ratio)
    return json.dumps({"t": float(t), "level": level, "joint": joint, "ratio": r,
                       "emitted_unix_s": float(emitted_unix_s)}, allow_nan=False)


def live_text(latest: Latest) -> str:
    """The live line's text (module docstring)."""
    feet = " ".join(str(k + 1) for k in np.flatnonzero(latest.loaded)) or "none"
    if math.isfinite(latest.max_ratio):
        peak = f"max {100 * latest.max_ratio:5.1f} % {latest.joint}"
    else:
        peak = "max   n/a (no statically stable estimate)"
    return f"t {latest.t - latest.t0:.2f} s | {peak} | loaded {feet}"


def alarm_text(alarm: Alarm, threshold: float, t0: float = 0.0) -> str:
    """The stderr line of one alarm (``t0``: the log's first sample, s)."""
    late = (" (late: seen once the samples after it were read)" if alarm.late else "")
    return (f"swaylab watch: {alarm.level.upper()} at t {alarm.t - t0:.2f} s (stamp "
            f"{alarm.t:.3f}): {alarm.joint} at {100 * alarm.ratio:.1f} % of tau_max "
            f"({alarm.level} {100 * threshold:g} %){late}")


class Console:
    """Writes the lines of the module docstring to ``err`` (text) and ``out`` (JSON lines
    when ``jsonl``); ``tty``: ``err`` is a terminal (the live line is rewritten in place)."""

    def __init__(self, err: IO[str], out: IO[str], *, jsonl: bool, tty: bool,
                 thresholds: dict[str, float]) -> None:
        self.err, self.out, self.jsonl, self.tty = err, out, jsonl, tty
        self.thresholds = thresholds
        self._live_at = self._status_at = -math.inf
        self._open = False  # a live line without its newline on a terminal

    def _end_live(self) -> None:
        if self._open:
            self.err.write("\n")
            self._open = False

    def note(self, text: str) -> None:
        """A message line on stderr (``swaylab watch: ...``)."""
        self._end_live()
        self.err.write(f"swaylab watch: {text}\n")
        self.err.flush()

    def alarm(self, alarm: Alarm, now_unix_s: float, t0: float = 0.0) -> None:
        """One alarm: its stderr line and, with ``jsonl``, its JSON line (flushed at once);
        ``t0``: the log's first sample, s."""
        if self.jsonl:
            self.out.write(json_line(alarm.t, alarm.level, alarm.joint, alarm.ratio,
                                     now_unix_s) + "\n")
            self.out.flush()
        self._end_live()
        self.err.write(alarm_text(alarm, self.thresholds[alarm.level], t0) + "\n")
        self.err.flush()

    def tick(self, latest: Latest | None, now_unix_s: float) -> None:
        """The live line and the status line, each when its period has passed."""
        if latest is None:
            return
        if self.jsonl and now_unix_s - self._status_at >= STATUS_EVERY_S:
            self._status_at = now_unix_s
            ratio = latest.max_ratio if math.isfinite(latest.max_ratio) else None
            self.out.write(json_line(latest.t, "status", latest.joint, ratio, now_unix_s)
                           + "\n")
            self.out.flush()
        every = TTY_EVERY_S if self.tty else STATUS_EVERY_S
        if now_unix_s - self._live_at >= every:
            self._live_at = now_unix_s
            if self.tty:
                self.err.write("\r\x1b[K" + live_text(latest))
                self._open = True
            else:
                self.err.write(live_text(latest) + "\n")
            self.err.flush()

    def close(self) -> None:
        """End an open live line."""
        self._end_live()
        self.err.flush()
