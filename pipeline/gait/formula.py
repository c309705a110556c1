"""Gait formula and step sequences of periodic gaits for L legs (thesis §3.5.1, eqs. 3.9-3.10).

In: the hips of the L legs in {R} (their positions (L, 2) m, or only their azimuths (L,) rad)
and a heading of motion (rad, in {R}: 0 = +x = face 1). Out: the gait formula
g = {beta, phi_1..phi_n} (eq. 3.9) and the step sequence (1-based legs) it implies for a
one-leg-at-a-time discontinuous gait. Legs are identified by where their hips are relative to
the heading, never by their names.

Sides and order. With h the heading and l = h rotated +90 deg (to the left), a leg whose hip p
has p . l < 0 is on the right, else on the left; along its side the legs are ordered by
p . h (front = largest), ties by azimuth. (Given azimuths only, the hips are taken on the unit
circle: the order is then that of the angle to the heading.) *Reverse wave*: the right side from
front to rear, then the left side front to rear (placement runs front to rear, left side 180 deg
out of phase); *wave* (§3.5.1: "the legs on one side from back to front, followed by the other
side from back to front"): each side from rear to front, right side first.

* L = 6, ATHLETE out of face 1: reverse wave 6-5-4-1-2-3 with beta = 5/6 and
  phi = 0, 1/6, 1/3, -1/6, -1/3, -1/2 (eq. 3.10); wave 4-5-6-3-2-1.
* L = 4, legs LF RF LH RH walking forward: the wave is RH-RF-LH-LF, the *crawl* in the lateral
  sequence (each hind foot followed by the fore foot of its side, McGhee and Frank's most
  stable quadruped wave gait, §2), beta = 3/4; the reverse wave is RF-RH-LF-LH.
* L = 8, four legs a side numbered front to rear on the left (1-4) then on the right (5-8):
  the wave is 8-7-6-5-4-3-2-1, the reverse wave 5-6-7-8-1-2-3-4.

Leg phase phi_i (§3.5.1): the fraction of a cycle by which the placement of leg i lags behind the
placement of leg 1; here phi_i = (k_i - k_1) / n with k_i the position of leg i in the sequence.
The duty factor of a one-at-a-time gait is beta = (n - 1) / n (:func:`duty_factor`: more when the
body shifts with every foot down take part of the cycle, as in a discontinuous gait).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from pipeline.gait.errors import GaitPlanningError

GaitKind = Literal["reverse_wave", "wave"]


@dataclass(frozen=True)
class GaitFormula:
    """Eq. 3.9: duty factor ``beta`` (same for all legs) and leg phases ``phi`` (n,) (leg 1 = 0)."""

    beta: float
    phi: tuple[float, ...]

    @property
    def sequence(self) -> tuple[int, ...]:
        """Step sequence (1-based legs) in order of placement: ascending phase."""
        order = np.argsort(np.asarray(self.phi), kind="stable")
        return tuple(int(i) + 1 for i in order)


def face_heading_rad(face: int, n_legs: int = 6) -> float:
    """Heading (rad, in {R}) out of face ``face`` (1-based): face 1 is +x, faces go
    counter-clockwise every 360/n deg (face k lies between legs k-1 and k)."""
    if not 1 <= face <= n_legs:
        raise GaitPlanningError(f"face {face} does not exist: the body has faces 1..{n_legs}")
    return 2.0 * np.pi * (face - 1) / n_legs


def step_sequence(hips: np.ndarray, heading_rad: float,
                  kind: GaitKind = "reverse_wave") -> tuple[int, ...]:
    """Sequence (1-based legs) of a wave or reverse-wave gait toward ``heading_rad``.

    ``hips``: the hip positions (L, 2) m in {R}, or their azimuths (L,) rad in {R} (taken on
    the unit circle). See the module docstring for the side/order rule.
    """
    h = np.asarray(hips, dtype=float)
    if h.ndim == 1:
        h = np.stack([np.cos(h), np.sin(h)], axis=1)
    if h.ndim != 2 or h.shape[1] < 2 or len(h) < 3 or not np.all(np.isfinite(h)):
        raise GaitPlanningError("hips must be finite azimuths (n,) or positions (n, 2) with "
                                "n >= 3")
    if not np.isfinite(heading_rad):
        raise GaitPlanningError(f"heading must be a finite angle in rad, got {heading_rad!r}")
    xy = h[:, :2]
    fwd = np.array([np.cos(heading_rad), np.sin(heading_rad)])
    left_dir = np.array([-fwd[1], fwd[0]])
    scale = max(float(np.abs(xy).max()), 1e-12)
    along = np.round(xy @ fwd / scale, 9)  # ties within rounding are ties
    side = xy @ left_dir
    rel = np.angle(np.exp(1j * (np.arctan2(xy[:, 1], xy[:, 0]) - heading_rad)))
    right = np.flatnonzero(side < -1e-12 * scale)
    left = np.flatnonzero(side >= -1e-12 * scale)
    # front to rear: largest p.h first; ties by the angle to the heading
    right_ft = right[np.lexsort((-rel[right], -along[right]))]
    left_ft = left[np.lexsort((np.abs(rel[left]), -along[left]))]
    if kind == "reverse_wave":
        order = np.concatenate([right_ft, left_ft])
    elif kind == "wave":
        order = np.concatenate([right_ft[::-1], left_ft[::-1]])
    else:
        raise GaitPlanningError(f"gait kind must be 'reverse_wave' or 'wave', got {kind!r}")
    return tuple(int(i) + 1 for i in order)


def duty_factor(n_legs: int, shift_fraction: float = 0.0) -> float:
    """Duty factor beta of a one-leg-at-a-time gait of ``n_legs`` legs (§3.5.1): each leg is
    in the air for one of the n steps of a cycle; when a fraction ``shift_fraction`` in
    [0, 1) of the cycle goes to body shifts with every foot down (a discontinuous gait),
    beta = 1 - (1 - shift_fraction) / n >= (n - 1) / n."""
    if n_legs < 3:
        raise GaitPlanningError(f"a statically stable gait needs >= 3 legs, got {n_legs}")
    if not 0.0 <= shift_fraction < 1.0:
        raise GaitPlanningError(f"shift_fraction must lie in [0, 1), got {shift_fraction}")
    return 1.0 - (1.0 - shift_fraction) / n_legs


def gait_formula(sequence: tuple[int, ...]) -> GaitFormula:
    """Gait formula (eq. 3.9) of a one-leg-at-a-time sequence (eq. 3.10 for 6-5-4-1-2-3)."""
    n = len(sequence)
    if sorted(sequence) != list(range(1, n + 1)):
        raise GaitPlanningError(
            f"sequence {list(sequence)} must name every leg 1..{n} exactly once"
        )
    pos = {leg: k for k, leg in enumerate(sequence)}
    phi = tuple((pos[leg] - pos[1]) / n for leg in range(1, n + 1))
    return GaitFormula(beta=duty_factor(n), phi=phi)
