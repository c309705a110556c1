"""Footfalls and the ground under them: which feet are planted, and on what height.

In: sample times t (N,) s, the wheel centres of every foot in {R} (N, L, 3) m (forward
kinematics at the identity base pose), the :class:`~pipeline.estimate.motion.FootMotion`
flags, the feet whose joint angles are known (N, L) bool, and the heights of the first
stance's footfalls (L,) m (see :func:`first_stance_heights`). Out: :class:`Ground`: the swing
phases (N, L) bool, the ground height under every foot at every sample (N, L) m in {W}, and
the footfalls (:class:`Footfall`: leg, samples, height and its 1-sigma).

A foot that lands above or below the plane of the others is planted, not in the air (thesis
§5.3.5 and §7.5.1: bumps of 10-30 mm under a foot are terrain the gait must tolerate). So a
footfall's state is decided from the foot's own motion, never from its clearance over the
plane of the others, and its height is measured once, when it touches down:

- a planted foot (thresholds: :mod:`pipeline.estimate.support`'s ``CLEAR_UP_M`` and
  :mod:`pipeline.estimate.moves`' ``SWING_MIN_M``) leaves the ground in the first of its
  motion runs (it moves in {R}) that raises it more than ``CLEAR_UP_M`` above its footfall
  (or, at the log's first sample, carries it more than ``SWING_MIN_M`` sideways relative to
  the other planted feet: a log begun mid-swing); a later run that carries it sideways
  without raising or lowering it is a loaded foot sliding on its ground, still planted
  (:mod:`pipeline.estimate.slip` reports it; a body shift moves every foot in {R} and none
  relative to the others);
- a foot in the air touches down at the end of the first run that ends going down: some
  sample of the run lies more than ``CLEAR_UP_M`` above the run's end and higher above it
  than ``PLANT_SLOPE`` times its horizontal distance from it (a plant comes down steeply at
  its end; a swing that ends over lower ground does not);
- its ground height is then its tire bottom's height above {W}'s z = 0 at touchdown, given
  by the other planted feet on their own footfalls: with every planted foot's wheel centre
  lowered by its ground height along the vertical, c'_i = c_i - g_i n, the planted feet are
  coplanar again and that plane is the level ground z = 0 plus the wheel radius; the new
  foot's height over it, averaged from touchdown until a foot next moves on its own (body
shifts do not count), is g_new. Its
  sigma combines the scatter of that average with the other feet's sigmas through the plane
  fit (the heights of a long walk accumulate like a random walk).

While foot k is in the air its ground is the footfall it left until the highest sample of
the swing phase and the one it reaches after: eq. 2.10's lift height of a foot being lifted
or set down is over its own ground. Nothing here reads a plan.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.estimate.container import EstimatedFootfall
from pipeline.estimate.motion import FootMotion, runs
from pipeline.estimate.moves import SWING_MIN_M
from pipeline.estimate.support import CLEAR_UP_M, clearance, fit_plane

PLANT_SLOPE = 0.5
"""A run ends going down when the foot came down at least this steeply to its end (dz over
horizontal distance: a plant, even a diagonal one; a swing to a footfall 60 mm lower over a
0.3 m step has 0.2)."""
SMOOTH_S = 0.25
"""Encoder smoothing window, s: samples closer than this are not independent (for sigmas)."""


@dataclass(frozen=True)
class Footfall:
    """One footfall: leg (1-based), first and last sample index of the stance (inclusive),
    ground height of the tire bottom in {W} (m; z = 0 the first stance's mean) and its
    1-sigma (m). ``first`` True for the footfalls of the first stance (no touchdown seen)."""

    leg: int
    start: int
    end: int
    ground_z_m: float
    ground_z_sigma_m: float
    first: bool


@dataclass(frozen=True)
class Ground:
    """off (N, L) bool: the foot is in a swing phase (or its angles are unknown);
    ground_m (N, L) height of the ground under each foot in {W}, m (module docstring);
    footfalls: every stance of every foot, in order of touchdown; in_air_at_start (L,) bool:
    feet off the ground at the first sample (a log that begins mid-move)."""

    off: np.ndarray
    ground_m: np.ndarray
    footfalls: tuple[Footfall, ...]
    in_air_at_start: np.ndarray


def flattened(centres_m: np.ndarray, ground_m: np.ndarray, up_body: np.ndarray | None = None
              ) -> np.ndarray:
    """(N, L, 3) wheel centres lowered by their ground heights (N, L) along the vertical in
    {R} ``up_body`` (N, 3) (default the {R} z axis): planted feet become coplanar."""
    up = np.array([0.0, 0.0, 1.0]) if up_body is None else up_body[:, None, :]
    return np.asarray(centres_m - ground_m[..., None] * up)


def _heights(centres_m: np.ndarray, planted: np.ndarray, ground: np.ndarray, k: int,
             fallback: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(M,) height of foot k's wheel centre over the plane of the other planted feet (each
    lowered by its ground height), in {R} (M, L, 3), and (M,) whether the others define that
    plane; where they do not, over the ``fallback`` plane (3,) (the last one known: the body
    is taken as still), else NaN. ``planted`` (L,): the same feet planted at every sample."""
    others = planted.copy()
    others[k] = False
    flat = flattened(centres_m, np.broadcast_to(ground, centres_m.shape[:2]))
    coef, ok = fit_plane(flat, others)
    if fallback is not None:
        coef = np.where(ok[:, None], coef, fallback)
    h = clearance(centres_m[:, k:k + 1], coef)[:, 0]
    return np.where(ok | (fallback is not None), h, np.nan), ok


def _prediction_weights(xy_m: np.ndarray, use: np.ndarray, k: int) -> np.ndarray:
    """(L,) weights w with plane(x_k, y_k) = sum_j w_j z_j for the least-squares plane
    through the ``use`` feet at horizontal positions ``xy_m`` (L, 2)."""
    a = np.column_stack([xy_m, np.ones(len(xy_m))])[use]
    w = np.zeros(len(xy_m))
    w[use] = np.array([*xy_m[k], 1.0]) @ np.linalg.pinv(a)
    return w


def _relative_motion(centres_m: np.ndarray, others: np.ndarray, k: int, ref: int
                     ) -> np.ndarray:
    """(M,) horizontal motion of foot k over a run (centres (M, L, 3) in {R}) from sample
    ``ref`` of the run, relative to the ``others`` (L,) planted feet: the largest change of its
    horizontal distance to any of them (a body shift moves all feet in {R} alike and changes
    none of these distances)."""
    d = np.linalg.norm(centres_m[:, others, :2] - centres_m[:, k:k + 1, :2], axis=2)
    if d.shape[1] == 0:
        return np.linalg.norm(centres_m[:, k, :2] - centres_m[ref, k, :2], axis=1)
    return np.asarray(np.abs(d - d[ref]).max(axis=1))


def _descends(z_m: np.ndarray, dxy_m: np.ndarray) -> bool:
    """The run ends going down (module docstring): z (M,) height, dxy (M,) horizontal
    distance from the run's last sample."""
    dz = z_m - z_m[-1]
    return bool(np.any((dz > CLEAR_UP_M) & (dz > PLANT_SLOPE * dxy_m)))


def _touchdown(centres_m: np.ndarray, b: int, stop: int, k: int, planted: np.ndarray,
               others: np.ndarray, ground_m: np.ndarray, sigma_m: np.ndarray,
               last_plane: np.ndarray | None, z_last_m: float, dt_s: float
               ) -> tuple[float, float]:
    """The new ground height (m) of foot k touching down at sample ``b`` and its 1-sigma
    (m): its height over the ``planted`` (L,) feet's grounds ``ground_m`` (L,) averaged over
    samples b..stop-1 (until a foot next moves on its own; ``z_last_m``, the swing's last
    height, if none resolves), the sigma from that scatter (one independent sample per
    ``SMOOTH_S``) and from the ``others``' ground sigmas ``sigma_m`` (L,) weighted as they
    predict foot k's height."""
    n_legs = len(ground_m)
    h_after, _ = _heights(centres_m[b:stop], planted,
                          ground_m, k, last_plane)
    fin = h_after[np.isfinite(h_after)]
    g_new = float(np.mean(fin)) if fin.size else z_last_m
    n_eff = max(1.0, fin.size * dt_s / SMOOTH_S)
    s_meas = float(np.std(fin)) / np.sqrt(n_eff) if fin.size > 1 else 0.0
    w = (_prediction_weights(centres_m[b, :, :2], others, k) if others.sum() >= 3
         else np.zeros(n_legs))
    return g_new, float(np.sqrt(s_meas ** 2 + np.sum((w * sigma_m) ** 2)))


def _piecewise(changes: list[tuple[int, float]], n: int) -> np.ndarray:
    """(n,) the value of each sample from (first sample, value) changes sorted by sample."""
    at = np.array([c[0] for c in changes])
    val = np.array([c[1] for c in changes])
    return val[np.searchsorted(at, np.arange(n), side="right") - 1]


def track_footfalls(t_s: np.ndarray, centres_m: np.ndarray, motion: FootMotion,
                    resolvable: np.ndarray, first_heights_m: np.ndarray,
                    first_sigma_m: np.ndarray | float = 0.0) -> Ground:
    """Swing phases, ground heights and footfalls (module docstring).

    A foot already moving at the first sample, or whose first run carries it sideways or
    lowers it without raising it first (a planted foot does not slide, nor sink), was in the
    air at the start of the log (a log
    that begins mid-move): it is off until it touches down, and ``Ground.in_air_at_start``
    says so (its ``first_heights_m`` entry is unused). The others start planted at
    ``first_heights_m`` (L,) m with ``first_sigma_m``. Feet with unknown angles are off."""
    n, n_legs, _ = centres_m.shape
    own = motion.moving & resolvable
    events = sorted((int(a), int(b), k) for k in range(n_legs) for a, b in runs(own[:, k]))
    planted_now = np.ones(n_legs, dtype=bool)
    air0 = np.zeros(n_legs, dtype=bool)
    ground_now = np.asarray(first_heights_m, dtype=float).copy()
    sigma_now = np.broadcast_to(np.asarray(first_sigma_m, dtype=float), (n_legs,)).copy()
    since = np.zeros(n_legs, dtype=int)
    first = planted_now.copy()
    off = np.zeros((n, n_legs), dtype=bool)
    changes: list[list[tuple[int, float]]] = [[(0, float(g))] for g in ground_now]
    phase_start = np.full(n_legs, -1)
    footfalls: list[Footfall] = []
    dt = float(np.median(np.diff(t_s))) if n > 1 else 1.0
    # a footfall's height is averaged until a foot next moves on its own (body shifts move
    # every foot alike and leave the heights over the others as they are)
    starts = np.array([e[0] for e in events if not motion.shift[e[0]]], dtype=int)
    last_plane: np.ndarray | None = None
    for a, b, k in events:
        h, ok = _heights(centres_m[a:b + 1], planted_now,
                         ground_now, k, last_plane)
        if ok[0]:
            flat0 = flattened(centres_m[a:a + 1], ground_now[None])
            last_plane = fit_plane(flat0, planted_now & (np.arange(n_legs) != k))[0][0]
        if not np.isfinite(h).any():
            continue
        z = np.where(np.isfinite(h), h, np.nanmax(h))
        others = planted_now.copy()
        others[k] = False
        to_end = _relative_motion(centres_m[a:b + 1], others, k, -1)
        if planted_now[k]:
            rise = float(np.max(z - ground_now[k]))
            slide = float(np.max(_relative_motion(centres_m[a:b + 1], others, k, 0)))
            moved = rise > CLEAR_UP_M or slide > SWING_MIN_M or _descends(z, to_end)
            if a > 0 and rise <= CLEAR_UP_M and not _descends(z, to_end):
                continue  # a loaded foot sliding on its ground: planted (a slip, slip.py)
            if first[k] and moved and (a == 0 or rise <= CLEAR_UP_M):
                air0[k] = True  # moving at the start, or sliding or lowering: in the air
                phase_start[k] = 0
            elif rise <= CLEAR_UP_M and slide <= SWING_MIN_M:
                continue  # a planted foot's small motion (or noise): still planted
            else:
                footfalls.append(Footfall(k + 1, int(since[k]), a - 1, float(ground_now[k]),
                                          float(sigma_now[k]), bool(first[k])))
                phase_start[k] = a
            first[k] = False
            planted_now[k] = False
        if not _descends(z, to_end):
            continue
        # touchdown at b: the height over the others, averaged while nothing else moves
        later = starts[starts > b]
        g_new, s_new = _touchdown(centres_m, b, int(later[0]) if later.size else n, k,
                                  planted_now, others, ground_now, sigma_now, last_plane,
                                  float(z[-1]), dt)
        lo = int(phase_start[k])
        off[lo:b + 1, k] = True
        split = lo + int(np.argmax(centres_m[lo:b + 1, k, 2]))  # highest: old -> new ground
        if air0[k] and len(changes[k]) == 1:  # in the air since the start: its only ground
            changes[k] = [(0, g_new)]
        else:
            changes[k].append((split, g_new))
        ground_now[k], sigma_now[k] = g_new, s_new
        planted_now[k] = True
        since[k] = b + 1
        phase_start[k] = -1
    ground = np.empty((n, n_legs))
    for k in range(n_legs):
        if not planted_now[k]:  # an open swing phase at the end of the log: in the air
            off[int(phase_start[k]):, k] = True
        else:
            footfalls.append(Footfall(k + 1, int(since[k]), n - 1, float(ground_now[k]),
                                      float(sigma_now[k]), bool(first[k])))
        ground[:, k] = _piecewise(changes[k], n)
    footfalls.sort(key=lambda f: (f.start, f.leg))
    return Ground(off=off | ~resolvable, ground_m=ground, footfalls=tuple(footfalls),
                  in_air_at_start=air0)


def first_stance_rows(motion: FootMotion, resolvable: np.ndarray) -> np.ndarray:
    """(N,) bool: the samples before anything first moves (the first stance), at least the
    first sample with every foot's angles known (or the first sample)."""
    n = len(resolvable)
    moving = motion.moving.any(axis=1) | ~resolvable.all(axis=1)
    out = np.zeros(n, dtype=bool)
    first_move = int(np.argmax(moving)) if moving.any() else n
    out[:first_move] = True
    if not out.any():
        known = np.flatnonzero(resolvable.all(axis=1))
        out[known[0] if known.size else 0] = True
    return out


def first_stance_heights(centres_m: np.ndarray, up_body: np.ndarray | None = None,
                         planted: np.ndarray | None = None) -> np.ndarray:
    """(L,) ground heights of the first stance's footfalls, m: each wheel centre's height
    along the pre-sag vertical ``up_body`` (3,) in {R} (the IMU's, with the sag taken off)
    minus the mean over the ``planted`` (L,) feet (default all): z = 0 on the level plane
    through the first stance. Without ``up_body`` the planted feet are taken as coplanar:
    the heights are the distances from their best-fit plane (the plane's tilt is then the
    body's). ``centres_m`` (L, 3): the first stance, {R}."""
    use = np.ones(len(centres_m), dtype=bool) if planted is None else np.asarray(planted)
    if up_body is None:
        coef, ok = fit_plane(centres_m[None], use[None])
        if not ok[0]:
            return np.zeros(len(centres_m))
        return np.asarray(clearance(centres_m[None], coef)[0])
    up = np.asarray(up_body, dtype=float) / np.linalg.norm(up_body)
    z = centres_m @ up
    return np.asarray(z - z[use].mean())


def footfall_records(ground: Ground, t_s: np.ndarray, plant_ends_s: dict[int, list[tuple[float,
                                                                                       int]]]
                     ) -> tuple[EstimatedFootfall, ...]:
    """The footfalls as :class:`~pipeline.estimate.container.EstimatedFootfall` rows, each
    with the step whose plant made it: ``plant_ends_s`` maps a leg (1-based) to its plants'
    (end time s, step); the first stance's footfalls have step 0."""
    out = []
    for f in ground.footfalls:
        if f.start >= len(t_s):  # touched down on the log's last sample: no stance in the log
            continue
        t_down = float(t_s[f.start])
        step = 0
        if not f.first:
            cands = plant_ends_s.get(f.leg, [])
            if cands:
                step = min(cands, key=lambda c: abs(c[0] - t_down))[1]
        out.append(EstimatedFootfall(leg=f.leg, step=step, t_down=t_down,
                                     t_up=float(t_s[min(max(f.end, f.start), len(t_s) - 1)]),
                                     ground_z_m=f.ground_z_m,
                                     ground_z_sigma_m=f.ground_z_sigma_m))
    return tuple(out)
