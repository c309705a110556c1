"""Gait formula and step sequences of periodic gaits (thesis §3.5.1, eqs. 3.9-3.10).

In: the number of legs n, each hip's azimuth in {R} (rad) and a heading of motion (rad, in {R}:
0 = +x = face 1). Out: the gait formula g = {beta, phi_1..phi_n} (eq. 3.9) and the step sequence
(1-based legs) it implies for a one-leg-at-a-time discontinuous gait.

Sides and order. Relative to the heading, a leg whose hip azimuth lies in (-180 deg, 0) is on the
right, in [0, 180 deg] on the left. *Reverse wave*: the right side from front to rear, then the
left side front to rear (placement runs front to rear, left side 180 deg out of phase);
*wave*: each side from rear to front, right side first. For ATHLETE walking out face 1 this gives
the reverse wave 6-5-4-1-2-3 with beta = 5/6 and phi = 0, 1/6, 1/3, -1/6, -1/3, -1/2 (eq. 3.10)
and the wave 4-5-6-3-2-1.

Leg phase phi_i (§3.5.1): the fraction of a cycle by which the placement of leg i lags behind the
placement of leg 1; here phi_i = (k_i - k_1) / n with k_i the position of leg i in the sequence.
The duty factor of a one-at-a-time gait is beta = (n - 1) / n.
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


def step_sequence(hip_azimuth_rad: np.ndarray, heading_rad: float,
                  kind: GaitKind = "reverse_wave") -> tuple[int, ...]:
    """Sequence (1-based legs) of a wave or reverse-wave gait toward ``heading_rad``.

    ``hip_azimuth_rad`` (n,) rad in {R}. See the module docstring for the side/order rule.
    """
    az = np.asarray(hip_azimuth_rad, dtype=float)
    if az.ndim != 1 or len(az) < 3 or not np.all(np.isfinite(az)):
        raise GaitPlanningError("hip azimuths must be a finite (n,) array with n >= 3")
    if not np.isfinite(heading_rad):
        raise GaitPlanningError(f"heading must be a finite angle in rad, got {heading_rad!r}")
    rel = np.angle(np.exp(1j * (az - heading_rad)))  # (-pi, pi]
    rel = np.where(np.isclose(rel, -np.pi), np.pi, rel)
    right = np.flatnonzero(rel < -1e-12)
    left = np.flatnonzero(rel >= -1e-12)
    # front = small |rel|; rear = |rel| near pi
    right_ft = right[np.argsort(-rel[right])]  # -30 deg before -150 deg
    left_ft = left[np.argsort(rel[left])]
    if kind == "reverse_wave":
        order = np.concatenate([right_ft, left_ft])
    elif kind == "wave":
        order = np.concatenate([right_ft[::-1], left_ft[::-1]])
    else:
        raise GaitPlanningError(f"gait kind must be 'reverse_wave' or 'wave', got {kind!r}")
    return tuple(int(i) + 1 for i in order)


def gait_formula(sequence: tuple[int, ...]) -> GaitFormula:
    """Gait formula (eq. 3.9) of a one-leg-at-a-time sequence (eq. 3.10 for 6-5-4-1-2-3)."""
    n = len(sequence)
    if sorted(sequence) != list(range(1, n + 1)):
        raise GaitPlanningError(
            f"sequence {list(sequence)} must name every leg 1..{n} exactly once"
        )
    pos = {leg: k for k, leg in enumerate(sequence)}
    phi = tuple((pos[leg] - pos[1]) / n for leg in range(1, n + 1))
    return GaitFormula(beta=(n - 1) / n, phi=phi)
