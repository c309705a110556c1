"""Which feet move relative to the body, sample by sample, from the encoders alone.

In: sample times t (N,) s and the wheel centres of every foot in {R}, (N, L, 3) m (forward
kinematics of the smoothed joint angles at the identity base pose). Out: :class:`FootMotion`:
per-foot speed in {R} and boolean motion flags with hysteresis, and the shift flag.

A walking robot of the thesis' kind (ch. 3) moves either one foot (lift, swing, plant: only
that leg's contact point moves in {R}) or the body (shift: every planted foot moves in {R}
by the same rigid motion). So "foot k moves alone" marks its own moves and "at least three
feet move" a body shift; nothing here reads a plan.

Hysteresis: a foot is moving from where its speed first exceeds ``speed_on_m_s`` back to
where it last was below ``speed_off_m_s``, and forward to where it next drops below it (the
two-threshold rule run forwards and backwards in time). A shift is tested on the slope over
``shift_window_s`` (longer than the own moves' window when the log is noisy: a shift is slow
and moves every foot). A foot that moved in {R} by more than ``clear_up_m`` across a
joint-state gap, relative to the others (a shift moves every foot alike), is moving on the
samples either side of it even if its speed there stays under ``speed_on_m_s``: a lift the
gap hid. The thresholds come from the log's own noise (:mod:`pipeline.estimate.noise`);
without them, :data:`~pipeline.estimate.noise.DEFAULT_THRESHOLDS`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.estimate.noise import DEFAULT_THRESHOLDS, SPEED_WINDOW_S, Thresholds
from pipeline.estimate.smoothing import segments, smooth, window_samples

__all__ = ["SPEED_WINDOW_S", "FootMotion", "foot_motion", "hysteresis", "runs",
           "two_sided_hysteresis"]

MIN_SHIFT_FEET = 3
"""At least this many feet moving together in {R}: the body is moving (a shift)."""


@dataclass(frozen=True)
class FootMotion:
    """speed_m_s (N, L) m/s in {R}; moving (N, L) bool; shift (N,) bool: the body moves
    (>= MIN_SHIFT_FEET feet move together); solo (N, L) bool: the foot moves while the body
    does not (its own lift, swing or plant)."""

    speed_m_s: np.ndarray
    moving: np.ndarray
    shift: np.ndarray
    solo: np.ndarray

    @property
    def still(self) -> np.ndarray:
        """(N,) bool: nothing moves."""
        return np.asarray(~self.moving.any(axis=1))


def hysteresis(x: np.ndarray, on: float, off: float, initial: bool = False) -> np.ndarray:
    """Two-threshold state of ``x`` (N, ...) along axis 0: True once x > on, False once
    x < off, unchanged in between (``initial`` before the first crossing)."""
    ev = np.where(x > on, 1, np.where(x < off, -1, 0))
    n = x.shape[0]
    idx = np.where(ev != 0, np.arange(n).reshape((n,) + (1,) * (x.ndim - 1)), -1)
    last = np.maximum.accumulate(idx, axis=0)
    state = np.take_along_axis(ev, np.maximum(last, 0), axis=0) == 1
    out: np.ndarray = np.where(last < 0, initial, state)
    return out


def two_sided_hysteresis(x: np.ndarray, on: float, off: float) -> np.ndarray:
    """Runs of x > on extended backwards and forwards until x < off (see module docstring)."""
    fwd = hysteresis(x, on, off)
    bwd = hysteresis(x[::-1], on, off)[::-1]
    return fwd | bwd


def foot_motion(t_s: np.ndarray, centres_body_m: np.ndarray,
                limits: Thresholds | None = None) -> FootMotion:
    """Foot speeds and motion flags (module docstring); ``limits`` the log's thresholds."""
    lim = DEFAULT_THRESHOLDS if limits is None else limits
    seg = segments(np.asarray(t_s, dtype=float))
    vel = smooth(t_s, centres_body_m, SPEED_WINDOW_S, deriv=1)
    speed = _hold_gap_edges(np.linalg.norm(vel, axis=2), seg,
                            window_samples(t_s, SPEED_WINDOW_S) // 2)
    moving = two_sided_hysteresis(speed, lim.speed_on_m_s, lim.speed_off_m_s)
    for edge, jumped in zip(seg[1:, 0], _solo_across_gaps(centres_body_m, seg, lim.clear_up_m),
                            strict=True):
        moving[edge - 1:edge + 1, jumped] = True  # a foot's own move the gap hid
    if lim.shift_window_s == SPEED_WINDOW_S and lim.shift_on_m_s == lim.speed_on_m_s:
        speed_s, moving_s = speed, moving
    else:
        speed_s = _hold_gap_edges(
            np.linalg.norm(smooth(t_s, centres_body_m, lim.shift_window_s, deriv=1), axis=2),
            seg, window_samples(t_s, lim.shift_window_s) // 2)
        moving_s = two_sided_hysteresis(speed_s, lim.shift_on_m_s,
                                        lim.shift_on_m_s * lim.speed_off_m_s
                                        / lim.speed_on_m_s)
    core = moving_s.sum(axis=1) >= min(MIN_SHIFT_FEET, moving.shape[1])
    around = speed_s.mean(axis=1) > lim.shift_off_m_s
    around[seg[1:, 0]] = False  # a run of body motion does not bridge a joint-state gap
    shift = np.zeros_like(core)
    for a, b in runs(around):
        if core[a:b + 1].any():
            shift[a:b + 1] = True
    shift &= moving_s.sum(axis=1) >= 1
    shift = _join_across_gaps(shift, seg, window_samples(t_s, lim.shift_window_s),
                              _rigid_across_gaps(centres_body_m, seg, lim.clear_up_m))
    solo = moving & ~shift[:, None]
    return FootMotion(speed_m_s=speed, moving=moving, shift=shift, solo=solo)


def _hold_gap_edges(speed: np.ndarray, seg: np.ndarray, half: int) -> np.ndarray:
    """``speed`` (N, L) with the ``half`` samples next to each joint-state gap held at the
    value half a window inside: a local fit's slope at a segment's end extrapolates and
    amplifies the noise (the log does not say what happened in the gap)."""
    out = np.array(speed, dtype=float)
    for a, b in seg:  # one pass per gap-free segment
        if len(seg) == 1 or b - a <= 2 * half + 1 or half < 1:
            continue
        if a > 0:
            out[a:a + half] = out[a + half]
        if b < len(out):
            out[b - half:b] = out[b - half - 1]
    return out


def _rigid_across_gaps(centres_body_m: np.ndarray, seg: np.ndarray, step_m: float
                       ) -> np.ndarray:
    """(G,) bool per joint-state gap: at least ``MIN_SHIFT_FEET`` feet moved in {R} by more
    than ``step_m`` between the samples either side of it, all by about the same vector
    (within ``step_m`` of their median): the body shifted while the log said nothing."""
    out = np.zeros(max(len(seg) - 1, 0), dtype=bool)
    for g, edge in enumerate(seg[1:, 0]):  # one pass per gap
        d = centres_body_m[edge] - centres_body_m[edge - 1]
        moved = np.linalg.norm(d, axis=1) > step_m
        same = np.linalg.norm(d - np.median(d[moved], axis=0), axis=1) < step_m \
            if moved.any() else moved
        out[g] = bool((moved & same).sum() >= min(MIN_SHIFT_FEET, len(d)))
    return out


def _solo_across_gaps(centres_body_m: np.ndarray, seg: np.ndarray, step_m: float
                      ) -> np.ndarray:
    """(G, L) bool per joint-state gap and foot: the foot moved in {R} by more than
    ``step_m`` between the samples either side of the gap, relative to the feet's median
    motion there (a body shift moves every foot alike): a lift, swing or plant went on while
    the log said nothing, though its speed at the gap's edges (held, see
    :func:`_hold_gap_edges`) may stay under ``speed_on_m_s`` on a noisy log."""
    edges = seg[1:, 0]
    d = centres_body_m[edges] - centres_body_m[edges - 1]  # (G, L, 3)
    return np.linalg.norm(d - np.median(d, axis=1, keepdims=True), axis=2) > step_m


def _join_across_gaps(mask: np.ndarray, seg: np.ndarray, k: int,
                      bridge: np.ndarray | None = None) -> np.ndarray:
    """``mask`` (N,) with the samples between a True run ending within ``k`` samples before
    a joint-state gap and one starting within ``k`` after it set True: one move the gap cut
    (the filters near a segment edge see less of it). Where ``bridge`` (G,) says the move
    went on in the gap, the samples either side of it are set first."""
    out = np.array(mask, dtype=bool)
    for g, edge in enumerate(seg[1:, 0]):  # one pass per gap
        if bridge is not None and bridge[g]:
            out[edge - 1:edge + 1] = True
        before = np.flatnonzero(out[max(edge - k, 0):edge])
        after = np.flatnonzero(out[edge:edge + k])
        if before.size and after.size:
            out[max(edge - k, 0) + before[-1]:edge + after[0] + 1] = True
    return out


def runs(mask: np.ndarray) -> np.ndarray:
    """(R, 2) inclusive [start, end] indices of the True runs of a 1-D bool array."""
    m = np.asarray(mask, dtype=bool)
    if m.size == 0:
        return np.zeros((0, 2), dtype=int)
    d = np.diff(np.r_[0, m.astype(np.int8), 0])
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return np.stack([starts, ends], axis=1)
