"""Moves and steps from the data: lift, swing and plant of each foot, body shifts.

In: sample times t (N,) s, the :class:`~pipeline.estimate.motion.FootMotion` flags, the
swing phases (N, L) bool of :func:`pipeline.estimate.ground.track_footfalls` and every
foot's clearance over its own ground (N, L) m. Out: :class:`MoveSpan` intervals (sample
indices), turned into :class:`~pipeline.estimate.container.EstimatedMove` /
``EstimatedStep`` by :func:`summarise` with the per-sample torque ratios.

A swing phase of foot k (off the support) is cut along foot k's own motion runs inside it:
the first run is the lift and the last the plant when they only raise or lower the foot
(the robot holds still between moves, as ATHLETE does); a run that also carries the foot
sideways is cut where the clearance first reaches (last leaves) ``AIR_FRACTION`` of its
peak. What lies between is the swing if it carries the foot at least ``SWING_MIN_M``
sideways (a foot lifted and set down in place, as in a calibration routine, has none).
Runs of body motion (at least three feet moving together in {R}) are shifts, except a run
that lies inside a swing phase of some foot (most of its samples: in the sag-compensating
gait the planted legs start taking up the sag as the foot starts to unload, a sample before
its phase begins): the body moved while that foot was in the air,
so the run is part of that foot's move (the foot still moves in {R} then, and those samples
count as its own motion), not a shift of its own -- a shift moves the body on all its feet.
A step is a lift, swing and plant of one leg with the shift before it (thesis ch. 3's
step: ``↔ ↑k → ↓k``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from pipeline.estimate.container import EstimatedMove, EstimatedStep
from pipeline.estimate.motion import FootMotion, runs
from pipeline.estimate.noise import DEFAULT_THRESHOLDS, Thresholds
from pipeline.estimate.smoothing import GAP_FACTOR
from pipeline.estimate.support import CLEAR_UP_M

AIR_FRACTION = 0.9
SWING_MIN_M = 0.02
"""A foot carried less than this sideways while in the air was only lifted and set down."""
MIN_SHIFT_S = 0.1
"""Body-motion runs shorter than this are noise, not shifts."""


@dataclass(frozen=True)
class MoveSpan:
    """kind, leg (1-based, 0 for a shift), first and last sample index (inclusive)."""

    kind: str
    leg: int
    start: int
    end: int


def _horizontal(xy: np.ndarray, a: int, b: int) -> float:
    """Largest horizontal excursion (m) of a foot over samples a..b from its position at a."""
    if b <= a:
        return 0.0
    return float(np.linalg.norm(xy[a:b + 1] - xy[a], axis=1).max())


def _foot_moves(leg: int, lo: int, hi: int, own: np.ndarray, h: np.ndarray,
                xy: np.ndarray) -> list[MoveSpan]:
    """Lift, swing, plant of one swing phase [lo, hi] (module docstring). ``own`` (N,) the
    foot's own motion, ``h`` (N,) clearance m, ``xy`` (N, 2) wheel centre in {R} m."""
    inner = runs(own[lo:hi + 1]) + lo
    if len(inner) == 0:
        inner = np.array([[lo, hi]])
    first, last = inner[0], inner[-1]
    seg = np.nan_to_num(h[lo:hi + 1], nan=0.0)
    high = np.flatnonzero(seg >= AIR_FRACTION * seg.max()) + lo
    up, down = (int(high[0]), int(high[-1])) if high.size else (int(first[1]), int(last[0]))
    # a run that only raises (lowers) the foot is all lift (plant); one that also carries it
    # sideways once in the air ends its lift where the foot reaches the air (the plant
    # begins where it leaves it)
    lift_end = int(first[1])
    if len(inner) == 1 or _horizontal(xy, up, lift_end) >= SWING_MIN_M:
        lift_end = min(up, lift_end)
    plant_start = int(last[0])
    if len(inner) == 1 or _horizontal(xy, plant_start, down) >= SWING_MIN_M:
        plant_start = max(down, plant_start)
    # a log that begins (ends) with the foot in the air holds no lift (plant) of it
    up_at_start = lo == 0 and seg[0] > CLEAR_UP_M
    up_at_end = hi == len(h) - 1 and seg[-1] > CLEAR_UP_M
    out = [] if up_at_start else [MoveSpan("lift", leg, int(first[0]), lift_end)]
    moving = inner[(inner[:, 1] > lift_end) & (inner[:, 0] < plant_start)]
    if plant_start > lift_end and _horizontal(xy, lift_end, plant_start) >= SWING_MIN_M:
        a = max(lift_end, int(moving[0, 0])) if len(moving) else lift_end
        b = min(plant_start, int(moving[-1, 1])) if len(moving) else plant_start
        out.append(MoveSpan("swing", leg, a, b))
    elif up_at_end and len(moving):  # carried sideways when the log ends: a swing begun
        out.append(MoveSpan("swing", leg, max(lift_end, int(moving[0, 0])), int(moving[-1, 1])))
    if not up_at_end:
        out.append(MoveSpan("plant", leg, plant_start, int(last[1])))
    return out


def find_moves(t_s: np.ndarray, motion: FootMotion, off: np.ndarray, clearance_m: np.ndarray,
               centres_body_m: np.ndarray, limits: Thresholds | None = None
               ) -> list[MoveSpan]:
    """Every move in the log, in time order (module docstring); ``centres_body_m`` (N, L, 3)
    the wheel centres in {R}, m (a swing carries its foot sideways)."""
    clear_up_m = (DEFAULT_THRESHOLDS if limits is None else limits).clear_up_m
    spans: list[MoveSpan] = []
    body = runs(motion.shift)
    carried = np.zeros(len(body), dtype=bool)  # body runs that lie inside a swing phase
    for k in range(off.shape[1]):
        for lo, hi in runs(off[:, k]):
            h = clearance_m[lo:hi + 1, k]
            if not (np.isfinite(h).all() and h.max() > clear_up_m):
                continue  # not a swing of this foot (e.g. no ground plane found there)
            # most of the run inside the phase: the body may start moving as the foot starts
            # to unload (the planted legs taking up the sag, the sag-compensating gait)
            overlap = np.minimum(body[:, 1], hi) - np.maximum(body[:, 0], lo) + 1
            inside = 2 * overlap > body[:, 1] - body[:, 0] + 1
            carried |= inside
            solo = np.array(motion.solo[:, k])
            for a, b in body[inside]:  # the body moved while foot k was in the air
                solo[a:b + 1] = motion.moving[a:b + 1, k]
            own = _across_gaps(t_s, solo, h, int(lo), int(hi), clear_up_m)
            lo = lo - 1 if own[lo - 1] and lo > 0 else lo  # a lift hidden by a gap
            hi = hi + 1 if hi + 1 < own.size and own[hi + 1] else hi
            spans += _foot_moves(k + 1, int(lo), int(hi), own, clearance_m[:, k],
                                 centres_body_m[:, k, :2])
    for a, b in body[~carried]:
        if t_s[b] - t_s[a] >= MIN_SHIFT_S:
            spans.append(MoveSpan("shift", 0, int(a), int(b)))
    spans.sort(key=lambda s: (s.start, s.end))
    return spans


def step_numbers(spans: Sequence[MoveSpan | EstimatedMove]) -> list[int]:
    """Step of every span: a lift opens a step; a shift belongs to the step whose lift comes
    next (a trailing shift to the last step); swing and plant to the open step."""
    lifts = 0
    steps = []
    total = sum(1 for s in spans if s.kind == "lift")
    for s in spans:
        if s.kind == "lift":
            lifts += 1
            steps.append(lifts)
        elif s.kind == "shift":
            steps.append(min(lifts + 1, max(total, 1)))
        else:
            steps.append(max(lifts, 1))
    return steps


def _peak(ratio: np.ndarray, crit: np.ndarray, a: int, b: int, names: tuple[str, ...]
          ) -> tuple[float, str]:
    seg = ratio[a:b + 1]
    if not np.isfinite(seg).any():
        return float("nan"), ""
    i = a + int(np.nanargmax(seg))
    return float(ratio[i]), names[int(crit[i])] if crit[i] >= 0 else ""


def summarise(spans: list[MoveSpan], t_s: np.ndarray, names: tuple[str, ...],
              max_ratio: np.ndarray, critical: np.ndarray, max_ratio_measured: np.ndarray,
              critical_measured: np.ndarray, contact_presag_m: np.ndarray,
              base_pose: np.ndarray) -> tuple[tuple[EstimatedMove, ...], tuple[EstimatedStep, ...]]:
    """Moves and steps with their peak torque ratios (modelled and measured) and joints.

    ``max_ratio`` / ``max_ratio_measured`` (N,), ``critical`` / ``critical_measured`` (N,)
    joint columns (-1 none), ``contact_presag_m`` (N, L, 3) {W}, ``base_pose`` (N, 7) sagged."""
    steps_of = step_numbers(spans)
    moves = []
    for i, (s, step) in enumerate(zip(spans, steps_of, strict=True)):
        p, c = _peak(max_ratio, critical, s.start, s.end, names)
        pm, cm = _peak(max_ratio_measured, critical_measured, s.start, s.end, names)
        moves.append(EstimatedMove(index=i, kind=s.kind, leg=s.leg, step=step,
                                   t_start=float(t_s[s.start]), t_end=float(t_s[s.end]),
                                   peak_tau_ratio=p, critical_joint=c,
                                   peak_tau_ratio_measured=pm, critical_joint_measured=cm))
    steps = []
    for number in sorted({st for s, st in zip(spans, steps_of, strict=True) if s.kind == "lift"}):
        mine = [s for s, st in zip(spans, steps_of, strict=True) if st == number]
        lift = next(s for s in mine if s.kind == "lift")
        plant = next((s for s in mine if s.kind == "plant" and s.leg == lift.leg), None)
        shift = next((s for s in mine if s.kind == "shift" and s.end <= lift.start), None)
        a = shift.start if shift is not None else lift.start
        b = plant.end if plant is not None else max(s.end for s in mine)
        p, c = _peak(max_ratio, critical, a, b, names)
        pm, cm = _peak(max_ratio_measured, critical_measured, a, b, names)
        leg = lift.leg - 1
        steps.append(EstimatedStep(
            step=number, leg=lift.leg, t_start=float(t_s[a]), t_end=float(t_s[b]),
            peak_tau_ratio=p, critical_joint=c, peak_tau_ratio_measured=pm,
            critical_joint_measured=cm,
            lift_contact_world_m=contact_presag_m[_before_gap(t_s, lift.start), leg].copy(),
            plant_contact_world_m=(contact_presag_m[plant.end, leg].copy() if plant is not None
                                   else np.full(3, np.nan)),
            base_pose_at_lift=base_pose[_before_gap(t_s, lift.start)].copy()))
    return tuple(moves), tuple(steps)


def _across_gaps(t_s: np.ndarray, own: np.ndarray, h: np.ndarray, lo: int, hi: int,
                 clear_up_m: float) -> np.ndarray:
    """The foot's own-motion flags (N,) with a lift (plant) that a joint-state gap hid made
    visible: a swing phase [lo, hi] (clearance ``h`` over it) that begins (ends) right at a
    gap with the foot already in the air moved across the gap, so the samples either side
    of it are marked as its own motion."""
    out = np.array(own, dtype=bool)
    if t_s.size < 3:
        return out
    big = GAP_FACTOR * float(np.median(np.diff(t_s)))
    if lo > 0 and t_s[lo] - t_s[lo - 1] > big and h[0] > clear_up_m:
        out[lo - 1:lo + 1] = True
    if hi + 1 < t_s.size and t_s[hi + 1] - t_s[hi] > big and h[-1] > clear_up_m:
        out[hi:hi + 2] = True
    return out


def _before_gap(t_s: np.ndarray, i: int) -> int:
    """``i``, or the sample before it when a joint-state gap ends at ``i`` (a lift that began
    in the gap: the foot was last seen on the ground, and the body in its lift pose, there)."""
    if i > 0 and t_s.size > 2:
        dt = float(np.median(np.diff(t_s)))
        if t_s[i] - t_s[i - 1] > GAP_FACTOR * dt:
            return i - 1
    return i


def with_measured_peaks(moves: tuple[EstimatedMove, ...], steps: tuple[EstimatedStep, ...],
                        t_s: np.ndarray, max_ratio_measured: np.ndarray,
                        critical_measured: np.ndarray, names: tuple[str, ...]
                        ) -> tuple[tuple[EstimatedMove, ...], tuple[EstimatedStep, ...]]:
    """Moves and steps with their measured peaks taken from the (N,) per-sample measured
    ratios (used once the whole log's sensor bias is known)."""
    def span(a: float, b: float) -> tuple[int, int]:
        return int(np.searchsorted(t_s, a, "left")), int(np.searchsorted(t_s, b, "right")) - 1

    out_m = []
    for m in moves:
        pm, cm = _peak(max_ratio_measured, critical_measured, *span(m.t_start, m.t_end), names)
        out_m.append(replace(m, peak_tau_ratio_measured=pm, critical_joint_measured=cm))
    out_s = []
    for s in steps:
        pm, cm = _peak(max_ratio_measured, critical_measured, *span(s.t_start, s.t_end), names)
        out_s.append(replace(s, peak_tau_ratio_measured=pm, critical_joint_measured=cm))
    return tuple(out_m), tuple(out_s)


def renumbered(moves: Sequence[EstimatedMove], steps: Sequence[EstimatedStep]
               ) -> tuple[tuple[EstimatedMove, ...], tuple[EstimatedStep, ...]]:
    """Moves gathered from several windows, re-indexed in time order with their steps
    renumbered 1.. (as :func:`step_numbers` numbers one whole log)."""
    ordered = sorted(moves, key=lambda m: (m.t_start, m.t_end))
    numbers = step_numbers(ordered)
    out_m = tuple(replace(m, index=i, step=k) for i, (m, k) in enumerate(zip(ordered, numbers,
                                                                             strict=True)))
    out_s = tuple(replace(s, step=i + 1) for i, s in enumerate(sorted(steps,
                                                                      key=lambda s: s.t_start)))
    return out_m, out_s
