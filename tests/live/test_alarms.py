"""Alarms with hysteresis: a joint hovering at the threshold alarms once; the vectorised
batches agree with a sample-by-sample Schmitt trigger whatever the batch cuts."""

from __future__ import annotations

import numpy as np

from pipeline.live.alarms import HYSTERESIS, Alarm, AlarmState

NAMES = ("a", "b", "c")


def _reference(t: np.ndarray, ratio: np.ndarray, warn: float, fail: float) -> list[Alarm]:
    """The definition, one sample at a time."""
    out = []
    state = {("warn", j): False for j in range(ratio.shape[1])}
    state |= {("fail", j): False for j in range(ratio.shape[1])}
    for i in range(len(t)):
        for level, thr in (("warn", warn), ("fail", fail)):
            for j in range(ratio.shape[1]):
                r = ratio[i, j]
                if np.isnan(r):
                    continue
                if r >= thr and not state[level, j]:
                    state[level, j] = True
                    out.append(Alarm(float(t[i]), level, NAMES[j], float(r)))
                elif r < thr - HYSTERESIS:
                    state[level, j] = False
    return sorted(out, key=lambda a: (a.t, a.level != "warn", NAMES.index(a.joint)))


def test_hovering_joint_alarms_once() -> None:
    t = np.arange(200) * 0.01
    r = 0.9 + 0.005 * np.sin(np.arange(200))  # 0.895 .. 0.905 around the warn ratio
    ratio = np.stack([r, np.full(200, 0.5), np.full(200, np.nan)], axis=1)
    alarms = AlarmState(NAMES, 0.9, 1.0).feed(t, ratio)
    assert [(a.level, a.joint) for a in alarms] == [("warn", "a")]
    assert alarms[0].ratio >= 0.9


def test_rearmed_only_below_the_hysteresis() -> None:
    t = np.arange(6.0)
    r = np.array([0.91, 0.885, 0.92, 0.87, 0.95, 1.02])
    ratio = np.stack([r, r - 0.5, r - 0.5], axis=1)
    alarms = AlarmState(NAMES, 0.9, 1.0).feed(t, ratio)
    assert [(a.t, a.level) for a in alarms] == [(0.0, "warn"), (4.0, "warn"), (5.0, "fail")]


def test_batches_equal_the_sample_by_sample_definition() -> None:
    rng = np.random.default_rng(4)
    n = 3000
    t = np.arange(n) * 0.01
    walk = 0.9 + 0.05 * np.sin(np.arange(n)[:, None] * [0.01, 0.023, 0.05]) \
        + rng.normal(0, 0.01, (n, 3))
    walk[rng.random((n, 3)) < 0.05] = np.nan  # legs in the air
    want = _reference(t, walk, 0.9, 1.0)
    assert len(want) > 10
    for cuts in ([n], [1, 2, 3, 500, 501, 2999, n], [*range(37, n, 37), n]):
        state = AlarmState(NAMES, 0.9, 1.0)
        got: list[Alarm] = []
        a = 0
        for b in cuts:
            got += state.feed(t[a:b], walk[a:b])
            a = b
        assert got == want


def test_jump_over_both_levels_gives_both() -> None:
    ratio = np.array([[0.5, 0.5, 0.5], [1.2, 0.5, 0.5]])
    alarms = AlarmState(NAMES, 0.9, 1.0).feed(np.array([0.0, 0.01]), ratio)
    assert [(a.t, a.level, a.joint) for a in alarms] == [(0.01, "warn", "a"),
                                                          (0.01, "fail", "a")]
