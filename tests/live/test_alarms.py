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


def _final(state: AlarmState, t: np.ndarray, ratio: np.ndarray) -> list[tuple[object, ...]]:
    """A batch whose first estimate is final: fed, then settled; (t, level, joint, ratio)."""
    return [(a.t, a.level, a.joint, a.ratio)
            for a in [*state.feed(t, ratio), *state.settle(t, ratio)]]


def test_hovering_joint_alarms_once() -> None:
    t = np.arange(200) * 0.01
    r = 0.9 + 0.005 * np.sin(np.arange(200))  # 0.895 .. 0.905 around the warn ratio
    ratio = np.stack([r, np.full(200, 0.5), np.full(200, np.nan)], axis=1)
    alarms = _final(AlarmState(NAMES, 0.9, 1.0), t, ratio)
    assert [(a[1], a[2]) for a in alarms] == [("warn", "a")]
    assert alarms[0][3] >= 0.9


def test_rearmed_only_below_the_hysteresis() -> None:
    t = np.arange(6.0)
    r = np.array([0.91, 0.885, 0.92, 0.87, 0.95, 1.02])
    ratio = np.stack([r, r - 0.5, r - 0.5], axis=1)
    alarms = _final(AlarmState(NAMES, 0.9, 1.0), t, ratio)
    assert sorted((a[0], a[1]) for a in alarms) == [(0.0, "warn"), (4.0, "warn"),
                                                    (5.0, "fail")]


def test_batches_equal_the_sample_by_sample_definition() -> None:
    rng = np.random.default_rng(4)
    n = 3000
    t = np.arange(n) * 0.01
    walk = 0.9 + 0.05 * np.sin(np.arange(n)[:, None] * [0.01, 0.023, 0.05]) \
        + rng.normal(0, 0.01, (n, 3))
    walk[rng.random((n, 3)) < 0.05] = np.nan  # legs in the air
    want = [(a.t, a.level, a.joint, a.ratio) for a in _reference(t, walk, 0.9, 1.0)]
    assert len(want) > 10
    for cuts in ([n], [1, 2, 3, 500, 501, 2999, n], [*range(37, n, 37), n]):
        state = AlarmState(NAMES, 0.9, 1.0)
        got: list[tuple[object, ...]] = []
        a = 0
        for b in cuts:
            got += _final(state, t[a:b], walk[a:b])
            a = b
        assert sorted(got, key=_key) == want


def test_jump_over_both_levels_gives_both() -> None:
    ratio = np.array([[0.5, 0.5, 0.5], [1.2, 0.5, 0.5]])
    alarms = AlarmState(NAMES, 0.9, 1.0).feed(np.array([0.0, 0.01]), ratio)
    assert [(a.t, a.level, a.joint) for a in alarms] == [(0.01, "warn", "a"),
                                                          (0.01, "fail", "a")]


def _key(a: tuple[object, ...]) -> tuple[object, ...]:
    return (a[0], a[1] != "warn", NAMES.index(str(a[2])))


def test_first_estimate_does_not_rearm_what_the_revision_keeps_high() -> None:
    """A plant: the first estimate spreads the load (0.6), the revision puts it back on
    the joint (0.95): one alarm, then the revised samples that settle re-arm nothing until
    they fall below the hysteresis; a revised crossing of a joint not alarmed is late."""
    st = AlarmState(NAMES, 0.9, 1.0)
    t = np.arange(10) / 8
    first = np.tile([0.6, 0.5, 0.5], (10, 1))
    first[0, 0] = 0.95
    assert [(a.t, a.joint, a.late) for a in st.feed(t, first)] == [(0.0, "a", False)]
    revised = first.copy()
    revised[:, 0] = 0.95
    revised[:, 1] = [0.5] * 6 + [0.92] * 4
    late = st.revise(t, revised)
    assert [(a.t, a.joint, a.late) for a in late] == [(0.75, "b", True)]
    assert st.settle(t[:5], revised[:5]) == []  # still high: "a" stays alarmed
    later = np.tile([0.95, 0.92, 0.5], (3, 1))
    assert st.feed(t[-3:] + 1, later) == []
