"""The watch loop: follow the log, estimate what arrives, raise alarms, end when it stops.

In: :class:`WatchSettings` (the log, robot, mapping, springs, payload, warn / fail ratios,
idle time, ``--follow-dir``) and a :class:`~pipeline.live.lines.Console`. Out:
:class:`WatchResult`: one :class:`LogSession` per log followed (what was read of it, its
peak, its alarm count) and why the loop ended; the console received the live, alarm and
status lines on the way.

Each pass: poll the follower (:mod:`pipeline.live.follow`), decode the new messages
(:mod:`pipeline.live.samples`), estimate the new samples over the sliding window
(:mod:`pipeline.live.incremental`), hand the alarms the rows that settled, the revised ratios
of the seconds before the new rows, then the new ones (:mod:`pipeline.live.alarms`), tick the
console; sleep ``poll_s`` when nothing arrived. It ends when the recorder closed the log
(its footer; not with ``--follow-dir``, where a new file may follow), after ``idle_s``
seconds without growth (an error when no joint-state sample was ever read: nothing is
recording the log), or at Ctrl-C (``interrupted``). With ``--follow-dir`` the newest log of
the directory is followed and a log the recorder starts later (or a file replaced under the
watcher) becomes a new session; without it a replaced file is an error.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline.ingest.mapping import TopicMapping
from pipeline.live.alarms import AlarmState
from pipeline.live.errors import LiveError, LogReplacedError, NoGrowthError
from pipeline.live.follow import LogFollower, newest_log
from pipeline.live.incremental import WINDOW_S, LiveEstimator, LiveUpdate
from pipeline.live.lines import Console, Latest
from pipeline.live.samples import LiveSamples
from pipeline.robot.model import Robot
from pipeline.statics.springs import Springs

POLL_S = 0.05
"""Wall seconds between polls of a log that did not grow."""


@dataclass(frozen=True)
class WatchSettings:
    """What ``swaylab watch`` was asked (module docstring); ratios are fractions of tau_max."""

    log: Path
    robot: Robot
    mapping: TopicMapping
    springs: Springs | None
    payload_kg: float
    warn: float
    fail: float
    idle_s: float
    follow_dir: bool = False
    poll_s: float = POLL_S
    window_s: float = WINDOW_S


class LogSession:
    """One log followed: its follower, samples, estimator and alarms; ``latest`` the newest
    estimated sample, ``peak`` (ratio, joint, t) the highest live ratio, ``alarms`` the
    count raised, ``replaced``: the file was replaced under the watcher (nothing to write)."""

    def __init__(self, path: Path, s: WatchSettings) -> None:
        self.path = path
        self.follower = LogFollower(path)
        self.samples = LiveSamples(path, s.mapping, s.robot.joint_names, s.robot.name,
                                   s.window_s)
        self.estimator = LiveEstimator(s.robot, s.springs, s.payload_kg)
        self.alarm_state = AlarmState(s.robot.joint_names, s.warn, s.fail)
        self.names = s.robot.joint_names
        self.slice_s = 0.5 * s.window_s  # a backlog: estimated half a window at a time
        self.latest: Latest | None = None
        self.peak: tuple[float, str | None, float] = (-math.inf, None, math.nan)
        self.alarms = 0
        self.replaced = False

    @property
    def consumed(self) -> list[tuple[Path, int]]:
        """(storage file, bytes of whole records read) of every storage file started."""
        return [(f.path, f.consumed) for f in self.follower.followers]

    def step(self, console: Console, clock: Callable[[], float]) -> int:
        """One pass (module docstring); returns the bytes the log grew by."""
        rec = self.follower.poll()
        self.samples.add(rec)
        while self.samples.pending:
            window, n_new = self.samples.window(self.slice_s)
            up = self.estimator.update(window, n_new)
            if up is not None and len(up.new):
                self._rows(up, console, clock)
        return rec.grew

    def _rows(self, up: LiveUpdate, console: Console, clock: Callable[[], float]) -> None:
        t0 = self.samples.first_t_s
        rows = up.new
        st = self.alarm_state
        for alarm in [*st.settle(up.settled.t, up.settled.ratio),
                      *st.revise(up.revised.t, up.revised.ratio), *st.feed(rows.t, rows.ratio)]:
            self.alarms += 1
            console.alarm(alarm, clock(), t0)
        k = len(rows) - 1
        crit = int(rows.critical[k])
        self.latest = Latest(float(rows.t[k]), float(rows.max_ratio[k]),
                             self.names[crit] if crit >= 0 else None, rows.loaded[k], t0)
        if np.isfinite(rows.max_ratio).any():
            i = int(np.nanargmax(rows.max_ratio))
            if rows.max_ratio[i] > self.peak[0]:
                self.peak = (float(rows.max_ratio[i]), self.names[int(rows.critical[i])],
                             float(rows.t[i]))

    def drain(self) -> None:
        """A last poll for records that completed meanwhile (the footer of a log the
        recorder closed when it started the next); a file replaced by now is marked."""
        try:
            self.follower.poll()
        except LogReplacedError:
            self.replaced = True


@dataclass
class WatchResult:
    """The sessions in the order followed; ``interrupted``: ended by Ctrl-C; ``reason``:
    why the loop ended, as said on stderr."""

    sessions: list[LogSession] = field(default_factory=list)
    interrupted: bool = False
    reason: str = ""


def _next_log(s: WatchSettings, seen: set[Path]) -> Path | None:
    """With ``--follow-dir``, a log of the directory newer than those followed."""
    cand = newest_log(s.log)
    return cand if cand is not None and cand not in seen else None


def watch(s: WatchSettings, console: Console, clock: Callable[[], float] = time.time,
          sleep: Callable[[float], None] = time.sleep) -> WatchResult:
    """Run the loop of the module docstring until the log stops, closes or Ctrl-C."""
    res = WatchResult()
    seen: set[Path] = set()
    LiveEstimator(s.robot, s.springs, s.payload_kg).warm_up()
    last_growth = clock()
    try:
        while True:
            if s.follow_dir:
                new = _next_log(s, seen)
                if new is not None:
                    if res.sessions:
                        res.sessions[-1].drain()
                        console.note(f"the recorder started a new log, {new}; following it")
                    else:
                        console.note(f"following {new}")
                    res.sessions.append(LogSession(new, s))
                    seen.add(new)
                    last_growth = clock()
            elif not res.sessions:
                res.sessions.append(LogSession(s.log, s))
            grew = 0
            if res.sessions:
                cur = res.sessions[-1]
                try:
                    grew = cur.step(console, clock)
                except LogReplacedError as err:
                    if not s.follow_dir:
                        raise
                    cur.replaced = True
                    seen.discard(cur.path)
                    console.note(f"{err}; following the new file")
                    continue
                if cur.follower.finished and not s.follow_dir:
                    console.tick(cur.latest, clock())
                    _require_samples(s, res, f"{s.log} was closed by the recorder")
                    res.reason = f"{s.log} was closed by the recorder"
                    break
            now = clock()
            if grew:
                last_growth = now
            elif now - last_growth >= s.idle_s:
                _idle_end(s, res)
                break
            if res.sessions:
                console.tick(res.sessions[-1].latest, now)
            if not grew:
                sleep(s.poll_s)
    except KeyboardInterrupt:
        res.interrupted = True
        res.reason = "interrupted (Ctrl-C)"
    if not res.interrupted:
        for sess in res.sessions:
            sess.samples.check_names()  # a log shorter than the check's first second
    for sess in res.sessions[:-1]:
        sess.drain()
    console.close()
    return res


def _require_samples(s: WatchSettings, res: WatchResult, when: str) -> None:
    """Refuse a log that ended (``when``) without a joint-state sample: the reason the
    decoder gave (no joint-state topic), else that nothing was recorded."""
    if any(sess.samples.taken for sess in res.sessions):
        return
    problem = next((sess.samples.problem for sess in res.sessions if sess.samples.problem),
                   None)
    if problem is not None:
        raise LiveError(f"{problem} ({when})")
    raise NoGrowthError(f"{when}: is the recorder writing it? (no joint-state sample was "
                        "read)")


def _idle_end(s: WatchSettings, res: WatchResult) -> None:
    """The end after ``idle_s`` without growth: an error when no sample was ever read."""
    _require_samples(s, res, f"{s.log} did not grow for {s.idle_s:g} s")
    res.reason = f"{s.log} did not grow for {s.idle_s:g} s: the recording stopped"
