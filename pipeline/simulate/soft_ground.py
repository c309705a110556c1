"""Soft ground for the simulator: discs of {W} where a foot's vertical spring is softer.

In: soft patches (x, y, radius in m in {W}, factor), the contact targets (N, L, 3) m in {W},
the true tire :class:`~pipeline.statics.springs.Springs` and the spring-mass inputs of
:func:`pipeline.statics.compliant.solve_compliant`. Out: per sample and foot the factor of
the ground under it (N, L), the spring-mass solution with those springs, and each
footfall's effective stiffness for the truth sidecar.

A foot whose contact target lies inside a patch (horizontal distance to its centre at most
its radius) stands on ground that gives: its effective vertical spring, tire and ground in
series, 1/k = 1/k_tire + 1/k_ground, is ``factor`` x k_tire (so k_ground = k_tire f / (1 - f);
0 < f <= 1; overlapping patches multiply). For a two-stage tire both vertical stages are
scaled. The tangential springs are the tire's (thesis §2.2.2's k_xx, k_yy; a patch only
gives vertically). A planted foot's target is its footfall, so the factor is constant over
a stance; a foot in the air carries no load and its factor does not matter.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pipeline.simulate.errors import SimulationConfigError
from pipeline.statics.compliant import CompliantResult, solve_compliant
from pipeline.statics.springs import Springs


@dataclass(frozen=True)
class SoftPatch:
    """A disc of soft ground: centre (x_m, y_m) and radius_m in {W}, m; factor in (0, 1]."""

    x_m: float
    y_m: float
    radius_m: float
    factor: float


def soft_patches(values: Any) -> tuple[tuple[float, float, float, float], ...]:
    """Validated (x, y, radius, factor) quadruples (SimulationConfigError naming the bad one)."""
    try:
        out = tuple((float(x), float(y), float(r), float(f)) for x, y, r, f in values)
    except (TypeError, ValueError) as err:
        raise SimulationConfigError(
            f"soft_patches must be (x_m, y_m, radius_m, factor) quadruples, got {values!r}"
        ) from err
    for x, y, r, f in out:
        if not all(np.isfinite([x, y, r, f])) or r <= 0 or not 0 < f <= 1:
            raise SimulationConfigError(
                f"soft patch ({x:g}, {y:g}, {r:g}, {f:g}): the radius must be > 0 m and the "
                "factor in (0, 1] (a patch at 0.6 has 60 % of the tire's stiffness)")
    return out


def patch_factors(patches: tuple[tuple[float, float, float, float], ...],
                  contacts_world_m: np.ndarray) -> np.ndarray:
    """(N, L) factor of the ground under each contact target (N, L, 3) m (1: no patch)."""
    out = np.ones(contacts_world_m.shape[:2])
    for x, y, r, f in patches:
        d = np.hypot(contacts_world_m[..., 0] - x, contacts_world_m[..., 1] - y)
        out = np.where(d <= r, out * f, out)
    return out


def scaled_springs(springs: Springs, factors: np.ndarray) -> Springs:
    """``springs`` with each foot's vertical stage(s) scaled by ``factors`` (L,)."""
    return Springs.create(
        springs.n_legs, springs.k_xx_n_per_m, springs.k_yy_n_per_m,
        springs.k_zz_n_per_m * factors,
        None if springs.k_zz2_n_per_m is None else springs.k_zz2_n_per_m * factors,
        springs.f_break_n)


def solve_on_patches(contacts_world_m: np.ndarray, com_world_m: np.ndarray, weight_n: float,
                     springs: Springs, lift_m: np.ndarray, factors: np.ndarray
                     ) -> CompliantResult:
    """The spring-mass solution of every sample with its feet's ground factors (N, L): the
    samples that share one row of factors are solved together with those springs."""
    rows, group = np.unique(factors, axis=0, return_inverse=True)
    group = np.asarray(group).ravel()
    parts: list[tuple[np.ndarray, CompliantResult]] = []
    for g, row in enumerate(rows):
        sel = np.flatnonzero(group == g)
        parts.append((sel, solve_compliant(contacts_world_m[sel], com_world_m[sel], weight_n,
                                           scaled_springs(springs, row), lift_m[sel])))
    n = len(contacts_world_m)
    fields: dict[str, np.ndarray] = {}
    for name in CompliantResult.__dataclass_fields__:
        first = getattr(parts[0][1], name)
        out = np.empty((n, *first.shape[1:]), dtype=first.dtype)
        for sel, res in parts:
            out[sel] = getattr(res, name)
        fields[name] = out
    return CompliantResult(**fields)


def footfall_stiffness_truth(t_s: np.ndarray, in_contact: np.ndarray, factors: np.ndarray,
                             contacts_world_m: np.ndarray, springs: Springs
                             ) -> list[dict[str, float | int]]:
    """Each stance of each foot (a run of samples in contact, N, L bool, times t (N,) s) with
    its contact point x, y (m, {W}), ground factor and effective k_zz (N/m)."""
    out: list[dict[str, float | int]] = []
    for leg in range(in_contact.shape[1]):
        c = np.concatenate([[False], in_contact[:, leg], [False]]).astype(int)
        starts = np.flatnonzero(np.diff(c) == 1)
        ends = np.flatnonzero(np.diff(c) == -1) - 1
        for a, b in zip(starts, ends, strict=True):
            mid = (a + b) // 2
            f = float(factors[mid, leg])
            out.append({"leg": leg + 1, "t_down": float(t_s[a]), "t_up": float(t_s[b]),
                        "x_m": float(contacts_world_m[mid, leg, 0]),
                        "y_m": float(contacts_world_m[mid, leg, 1]), "factor": f,
                        "k_zz": float(springs.k_zz_n_per_m[leg]) * f})
    return sorted(out, key=lambda d: (d["t_down"], d["leg"]))
