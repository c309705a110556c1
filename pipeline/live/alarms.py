"""Warn and fail crossings per joint, with hysteresis (a Schmitt trigger per joint and level).

In: batches of torque ratios (n, J) (fractions of tau_max; NaN where the joint's leg is not
loaded) at their times (n,) s, the joint names, the warn and fail ratios. Out: the
:class:`Alarm` s, in time order. A joint alarms at a level when its ratio reaches the
level's ratio and it is not alarmed there; it is re-armed only once its ratio falls below
the level minus :data:`HYSTERESIS` (a joint hovering at the threshold alarms once, not at
every sample); NaN (leg in the air) changes nothing. The two levels are independent: a jump
from below warn to over fail gives a warn and a fail alarm at one sample.

The live estimate of a sample can change once the samples after it are read (a foot coming
down to plant is seen in the air only when its motion ends: the final estimate puts its load
on the other feet from the start of the plant). So a sample is seen three ways, and
:class:`AlarmState` takes all three:

- :meth:`~AlarmState.feed`: new samples, first estimate: alarm at once;
- :meth:`~AlarmState.revise`: the last seconds' samples as re-estimated now: a joint not
  alarmed that they take over a level alarms *late* (``Alarm.late``, its ``t`` the sample's);
- :meth:`~AlarmState.settle`: samples leaving the revised span, with their last estimate:
  only these re-arm a joint (a first estimate that a plant's load is spread over all the feet
  must not re-arm a joint that the revision then finds still over the level), and a
  crossing they hold that no earlier view showed alarms late.

Fed and settled batch by batch this is exactly the sample-by-sample Schmitt trigger
(tests/live/test_alarms.py), whatever the cuts. Vectorised over the joints; the settle loop
runs once per re-arm-and-cross within the batch (a few), not per sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

HYSTERESIS = 0.02
"""Ratio below a level at which a joint is re-armed, fraction of tau_max (2 points)."""


@dataclass(frozen=True)
class Alarm:
    """One crossing: t (s, header stamp), level ("warn" / "fail"), joint, ratio; ``late``:
    found on a revised estimate of an earlier sample."""

    t: float
    level: str
    joint: str
    ratio: float
    late: bool = False


class _Level:
    """One level's per-joint state: ``alarmed`` (J,) bool, the time of the last alarm and
    of the last re-arm (J,) s."""

    def __init__(self, name: str, ratio: float, n_joints: int) -> None:
        self.name, self.ratio = name, ratio
        self.alarmed = np.zeros(n_joints, bool)
        self.alarm_t = np.full(n_joints, -np.inf)
        self.rearm_t = np.full(n_joints, -np.inf)

    def alarms(self, t: np.ndarray, ratio: np.ndarray, names: tuple[str, ...], late: bool
               ) -> list[Alarm]:
        """The first sample per joint not alarmed, after its re-arm, at or over the level."""
        with np.errstate(invalid="ignore"):
            cand = ((ratio >= self.ratio) & ~self.alarmed[None, :]
                    & (t[:, None] > self.rearm_t[None, :]))
        hit = cand.any(axis=0)
        if not hit.any():
            return []
        first = np.argmax(cand, axis=0)
        self.alarmed |= hit
        self.alarm_t = np.where(hit, t[first], self.alarm_t)
        return [Alarm(float(t[first[j]]), self.name, names[j], float(ratio[first[j], j]), late)
                for j in np.flatnonzero(hit).tolist()]

    def rearm(self, t: np.ndarray, ratio: np.ndarray) -> bool:
        """Re-arm the alarmed joints at their first sample below the level minus the
        hysteresis after their alarm; whether any was."""
        with np.errstate(invalid="ignore"):
            cand = ((ratio < self.ratio - HYSTERESIS) & self.alarmed[None, :]
                    & (t[:, None] > self.alarm_t[None, :]))
        hit = cand.any(axis=0)
        if hit.any():
            first = np.argmax(cand, axis=0)
            self.alarmed &= ~hit
            self.rearm_t = np.where(hit, t[first], self.rearm_t)
        return bool(hit.any())


class AlarmState:
    """The per-joint alarm state across batches (module docstring)."""

    def __init__(self, joint_names: tuple[str, ...], warn: float, fail: float) -> None:
        self.names = joint_names
        self.levels = (_Level("warn", warn, len(joint_names)),
                       _Level("fail", fail, len(joint_names)))

    def _sorted(self, found: list[Alarm]) -> list[Alarm]:
        order = {"warn": 0, "fail": 1}
        return sorted(found, key=lambda a: (a.t, order[a.level], self.names.index(a.joint)))

    def feed(self, t: np.ndarray, ratio: np.ndarray) -> list[Alarm]:
        """Alarms of new samples: times (n,) s, ratios (n, J)."""
        return self._sorted([a for lv in self.levels
                             for a in lv.alarms(t, ratio, self.names, late=False)])

    def revise(self, t: np.ndarray, ratio: np.ndarray) -> list[Alarm]:
        """Late alarms from the revised ratios (n, J) of samples fed before, times (n,) s."""
        return self._sorted([a for lv in self.levels
                             for a in lv.alarms(t, ratio, self.names, late=True)])

    def settle(self, t: np.ndarray, ratio: np.ndarray) -> list[Alarm]:
        """Samples leaving the revised span, their last ratios (n, J), times (n,) s, in time
        order and after every sample settled before: re-arms, and the crossings that follow
        a re-arm inside them (late alarms)."""
        found: list[Alarm] = []
        for lv in self.levels:
            while True:
                rearmed = lv.rearm(t, ratio)
                new = lv.alarms(t, ratio, self.names, late=True)
                found += new
                if not rearmed and not new:
                    break
        return self._sorted(found)
