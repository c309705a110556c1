"""Warn and fail crossings per joint, with hysteresis (a Schmitt trigger per joint and level).

In: batches of torque ratios (n, J) (fractions of tau_max; NaN where the joint's leg is not
loaded), their times (n,) s, the joint names, the warn and fail ratios. Out: the
:class:`Alarm` s of the batch, in time order: a joint alarms at a level when its ratio
reaches the level's ratio and it was not already alarmed there; it is re-armed only once its
ratio falls below the level minus :data:`HYSTERESIS` (a joint hovering at the threshold
alarms once, not at every sample); NaN (leg in the air) keeps the state. The two levels are
independent: a jump from below warn to over fail gives a warn and a fail alarm at one sample.

Vectorised over the batch: the state after each sample is the last event (+1 reached,
-1 re-armed) up to it, carried forward with a running maximum of the event rows, starting
from the state the previous batch ended in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

HYSTERESIS = 0.02
"""Ratio below a level at which a joint is re-armed, fraction of tau_max (2 points)."""


@dataclass(frozen=True)
class Alarm:
    """One crossing: t (s, header stamp), level ("warn" / "fail"), joint, ratio."""

    t: float
    level: str
    joint: str
    ratio: float


def crossings(ratio: np.ndarray, threshold: float, state: np.ndarray,
              hysteresis: float = HYSTERESIS) -> tuple[np.ndarray, np.ndarray]:
    """Rising crossings of ``threshold`` in ``ratio`` (n, J) from the alarmed ``state`` (J,)
    bool before the batch: (rising (n, J) bool, the state after the batch (J,))."""
    n, _ = ratio.shape
    with np.errstate(invalid="ignore"):
        ev = np.where(ratio >= threshold, 1, np.where(ratio < threshold - hysteresis, -1, 0))
    rows = np.where(ev != 0, np.arange(n)[:, None], -1)
    last = np.maximum.accumulate(rows, axis=0) if n else rows
    cols = np.arange(ratio.shape[1])[None, :]
    now = np.where(last >= 0, ev[np.maximum(last, 0), cols] == 1, state[None, :])
    before = np.vstack([state[None, :], now[:-1]]) if n else now
    return now & ~before, (now[-1] if n else state.copy())


class AlarmState:
    """The per-joint alarm state across batches (module docstring)."""

    def __init__(self, joint_names: tuple[str, ...], warn: float, fail: float) -> None:
        self.names = joint_names
        self.levels = (("warn", warn), ("fail", fail))
        self.state = {lvl: np.zeros(len(joint_names), bool) for lvl, _ in self.levels}

    def feed(self, t: np.ndarray, ratio: np.ndarray) -> list[Alarm]:
        """The alarms of one batch: times (n,) s, ratios (n, J); in time order (warn before
        fail at one sample, joints in robot order)."""
        found: list[tuple[int, int, int, Alarm]] = []
        for k, (level, thr) in enumerate(self.levels):
            rising, self.state[level] = crossings(ratio, thr, self.state[level])
            for i, j in zip(*np.nonzero(rising), strict=True):
                found.append((int(i), k, int(j),
                              Alarm(float(t[i]), level, self.names[j], float(ratio[i, j]))))
        return [a for *_, a in sorted(found, key=lambda f: f[:3])]
