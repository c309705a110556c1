"""Walks that are not whole: where a log holds several continuous walks, and what they hold.

In: joint-state times t (N,) s, joint angles (N, J) rad (as logged, NaN where unknown) and the
IMU attitude (N, 4) x y z w on the same clock (NaN where absent). Out: the sample indices at
which a new continuous walk begins (:class:`Boundary`: index, reason, jumps), slices of a
:class:`~pipeline.ingest.telemetry.Telemetry`, and the plain sentence that says what the log
holds (:func:`describe`).

A robot of the thesis' kind moves slowly and continuously (ch. 3: statically stable, every
move from rest to rest); its joints cannot jump. So a new walk begins where, with the robot
at rest on both sides (no joint moving by more than ``JUMP_FACTOR`` times the log's own
sample-to-sample scatter over ``REST_S`` before and after), either the joint angles or the
IMU attitude jump by more than that between two joint-state samples (the robot was carried or
set up again: a "teleport" of a concatenated log), or no joint state came for longer than
``LONG_GAP_S`` (a pause across which nothing of the robot is known). A gap of a second or
two inside a walk, with the robot moving or not, is not a new walk. Nothing here reads a
plan.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.estimate.container import (
    Estimate,
    EstimatedFootfall,
    EstimatedMove,
    EstimatedSegment,
)
from pipeline.ingest.telemetry import Telemetry

JUMP_FACTOR = 30.0
"""A jump is this many times the log's median sample-to-sample joint change (its noise)."""
JUMP_FLOOR_RAD = float(np.radians(0.2))
"""...and at least this (a quantised, noise-free log has a median change of 0)."""
REST_S = 0.5
"""The robot must be at rest this long on both sides of a jump."""
LONG_GAP_S = 30.0
"""No joint state for longer than this: what the robot did meanwhile is unknown."""
HIDDEN_MOTION_FACTOR = 2.0
"""A jump across a stamp gap of at most :data:`HIDDEN_GAP_MAX_S` no larger than this many
times what the log's own fastest joint and attitude rates (99.9th percentile over the samples
without a gap) cover in the gap is a motion the gap hid (a lift inside a dropped second), not
the robot carried elsewhere."""
HIDDEN_GAP_MAX_S = 2.0
"""Gaps up to this long (shorter than one move of a slow walker) can hide the robot's own
motion; a robot is not carried elsewhere in them."""


@dataclass(frozen=True)
class Boundary:
    """A new walk begins at sample ``index``: reason (plain text), the largest joint jump
    (deg), the heading jump (deg, None without IMU) and the time without data (s)."""

    index: int
    reason: str
    joint_jump_deg: float
    heading_jump_deg: float | None
    gap_s: float


def _max_change(q: np.ndarray) -> np.ndarray:
    """(N-1,) largest joint change between successive samples, rad (NaN-free)."""
    d = np.abs(np.diff(q, axis=0))
    d = np.where(np.isfinite(d), d, 0.0)
    return np.asarray(d.max(axis=1)) if d.size else np.zeros(max(len(q) - 1, 0))


def _spread(dq: np.ndarray) -> float:
    """Largest |joint change| (rad) over a window of samples (M, J), NaN ignored."""
    d = np.abs(dq)
    return float(np.max(np.where(np.isfinite(d), d, 0.0), initial=0.0))


def find_boundaries(t_s: np.ndarray, q_rad: np.ndarray, imu_quat_xyzw: np.ndarray
                    ) -> list[Boundary]:
    """The starts of the second and later walks (module docstring), in time order."""
    n = len(t_s)
    if n < 3:
        return []
    step = _max_change(q_rad)
    tol = max(JUMP_FACTOR * float(np.median(step)), JUMP_FLOOR_RAD)
    dt = np.diff(t_s)
    typical = float(np.median(dt))
    rest = max(1, round(REST_S / typical))
    quat = np.asarray(imu_quat_xyzw, dtype=float)
    have = np.isfinite(quat).all(axis=1)
    att_jump = np.zeros(n - 1)
    head_jump = np.full(n - 1, np.nan)
    both = have[1:] & have[:-1]
    if both.any():
        a = Rotation.from_quat(quat[:-1][both])
        b = Rotation.from_quat(quat[1:][both])
        att_jump[both] = (b * a.inv()).magnitude()
        yaw = np.unwrap(np.stack([a.as_euler("ZYX")[:, 0], b.as_euler("ZYX")[:, 0]]), axis=0)
        head_jump[both] = np.abs(yaw[1] - yaw[0])
    cand = np.flatnonzero((step > tol) | (att_jump > tol) | (dt > LONG_GAP_S))
    hidden = _hidden_motion(step, att_jump, dt, typical)
    out: list[Boundary] = []
    for i in cand:  # boundary between samples i and i + 1
        before = q_rad[max(0, i - rest):i + 1]
        after = q_rad[i + 1:i + 2 + rest]
        still = (_spread(before - before[-1]) <= tol and _spread(after - after[0]) <= tol)
        jumped = step[i] > tol or att_jump[i] > tol
        if dt[i] > LONG_GAP_S:
            why = f"no joint state for {dt[i]:.1f} s"
        elif hidden[i]:
            continue  # the robot moved itself during a short gap
        elif still and jumped:
            why = "the robot was moved while at rest"
        else:
            continue
        if i + 1 - (out[-1].index if out else 0) < 2:
            continue
        out.append(Boundary(index=int(i + 1), reason=why,
                            joint_jump_deg=float(np.degrees(step[i])),
                            heading_jump_deg=(None if not np.isfinite(head_jump[i])
                                              else float(np.degrees(head_jump[i]))),
                            gap_s=float(dt[i])))
    return out


def _hidden_motion(step: np.ndarray, att_jump: np.ndarray, dt: np.ndarray, typical: float
                   ) -> np.ndarray:
    """(N-1,) bool: a stamp gap (longer than 1.5 periods, at most :data:`HIDDEN_GAP_MAX_S`)
    across which the joint change
    ``step`` (rad) and the attitude change ``att_jump`` (rad) are within
    :data:`HIDDEN_MOTION_FACTOR` times the log's own fastest rates times the gap."""
    gap = dt > 1.5 * typical
    normal = ~gap & (dt > 0)
    if not normal.any() or not gap.any():
        return np.zeros(dt.size, dtype=bool)
    q_rate = float(np.quantile(step[normal] / dt[normal], 0.999))
    a_rate = float(np.quantile(att_jump[normal] / dt[normal], 0.999))
    reach = HIDDEN_MOTION_FACTOR * dt
    return (gap & (dt <= HIDDEN_GAP_MAX_S) & (step <= reach * q_rate)
            & (att_jump <= reach * a_rate))


def telemetry_rows(tel: Telemetry, a: int, b: int) -> Telemetry:
    """The samples a..b-1 of ``tel`` (every per-sample array sliced; range topics kept)."""
    n = len(tel)
    cut = {f.name: getattr(tel, f.name)[a:b] for f in dataclasses.fields(tel)
           if isinstance(getattr(tel, f.name), np.ndarray) and len(getattr(tel, f.name)) == n}
    return dataclasses.replace(tel, **cut)


def describe(segments: Sequence[EstimatedSegment]) -> str:
    """One plain sentence: how many walks the log holds, their steps, what lay between."""
    if not segments:
        return "the log holds no walk"
    steps = [g.n_steps for g in segments]
    if len(segments) == 1:
        if steps[0] == 0:
            return "no step: the log holds a stance only"
        return f"the log holds one walk of {steps[0]} step{'s' if steps[0] != 1 else ''}"
    counts = ", ".join(str(s) for s in steps[:-1]) + f" and {steps[-1]}"
    parts = [f"the log holds {len(segments)} walks, {counts} steps"]
    for g in segments[1:]:
        what = g.reason
        jumps = []
        if g.joint_jump_deg is not None:
            jumps.append(f"joints by up to {g.joint_jump_deg:.1f} deg")
        if g.heading_jump_deg is not None:
            jumps.append(f"heading by {g.heading_jump_deg:.1f} deg")
        gap = f" after {g.gap_s:.1f} s without data" if g.gap_s and g.gap_s > 1.0 else ""
        parts.append(f"{what} at t = {g.t_start - segments[0].t_start:.1f} s{gap}"
                     + (f" ({', '.join(jumps)})" if jumps else ""))
    return "; ".join(parts)


def renumber(segments: Sequence[EstimatedSegment], footfalls: Sequence[EstimatedFootfall],
             moves: Sequence[EstimatedMove]
             ) -> tuple[tuple[EstimatedSegment, ...], tuple[EstimatedFootfall, ...]]:
    """Segments and footfalls gathered from the windows of a long log, renumbered against
    the log's moves (already renumbered): each segment's index, first step and step count,
    each footfall's step (the step of the plant of its leg that ended nearest its
    touchdown; 0 for a first stance)."""
    segs = sorted(segments, key=lambda g: g.t_start)
    lifts = sorted((m.t_start, m.step) for m in moves if m.kind == "lift")
    out_s = []
    for i, g in enumerate(segs):
        end = segs[i + 1].t_start if i + 1 < len(segs) else np.inf
        mine = [st for t, st in lifts if g.t_start <= t < end]
        before = [st for t, st in lifts if t < g.t_start]
        out_s.append(dataclasses.replace(g, index=i, n_steps=len(mine),
                                         first_step=(max(before) if before else 0) + 1))
    plants: dict[int, list[tuple[float, int]]] = {}
    for m in moves:
        if m.kind == "plant":
            plants.setdefault(m.leg, []).append((m.t_end, m.step))
    out_f = []
    for f in sorted(footfalls, key=lambda f: (f.t_down, f.leg)):
        cands = plants.get(f.leg, [])
        step = (min(cands, key=lambda c: abs(c[0] - f.t_down))[1] if f.step and cands
                else f.step)
        out_f.append(dataclasses.replace(f, step=step))
    return tuple(out_s), tuple(out_f)


def segment_estimate(est: Estimate, seg: EstimatedSegment) -> Estimate:
    """The part of ``est`` that is one walk: its samples, moves, steps (renumbered from 1)
    and footfalls, its own first stance (``initial_contacts_world_m``) and the segment
    itself as its only segment (for the planner, which costs one continuous walk)."""
    t = np.asarray(est.t)
    rows = (t >= seg.t_start) & (t <= seg.t_end)
    per_sample = {f.name: getattr(est, f.name)[rows] for f in dataclasses.fields(est)
                  if isinstance(getattr(est, f.name), np.ndarray)
                  and getattr(est, f.name).shape[:1] == t.shape}
    off = seg.first_step - 1

    def inside(a: float) -> bool:
        return seg.t_start <= a <= seg.t_end

    moves = tuple(dataclasses.replace(m, step=m.step - off) for m in est.moves
                  if inside(m.t_start))
    steps = tuple(dataclasses.replace(s, step=s.step - off) for s in est.steps
                  if inside(s.t_start) and off < s.step <= off + seg.n_steps)
    feet = tuple(dataclasses.replace(f, step=f.step - off if f.step else 0)
                 for f in est.footfalls if inside(f.t_down))
    contacts = (est.initial_contacts_world_m if seg.initial_contacts_world_m is None
                else np.asarray(seg.initial_contacts_world_m, dtype=float))
    return dataclasses.replace(est, **per_sample, moves=moves, steps=steps, footfalls=feet,
                               initial_contacts_world_m=contacts,
                               segments=(dataclasses.replace(seg, index=0, first_step=1),))
