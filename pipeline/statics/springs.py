"""Tire spring constants: the diagonal contact stiffness of thesis eq. 2.4 per foot.

In: stiffness values per foot (N/m) and, for a two-stage tire such as the Michelin Tweel, a
second vertical stiffness and the load at which it takes over. Out: a validated, frozen
:class:`Springs` used by :mod:`pipeline.statics.compliant` and written by ``calibration``.

Vertical force of foot i at compression delta >= 0 (m):
    linear:     f_z = k_zz * delta
    two-stage:  f_z = k_zz * delta                      for delta <= f_break / k_zz
                f_z = f_break + k_zz2 * (delta - f_break / k_zz)   beyond.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.errors import SpringsError

KGF_N = 9.80665
"""One kilogram-force in newtons (stiffness in kgf/mm x 9806.65 = N/m)."""

ATHLETE_PNEUMATIC_K_N_PER_M = 4.0 * KGF_N * 1000.0
"""Default tire stiffness, 4 kgf/mm (thesis 2.2.3: 3-5 kgf/mm at 8 psi), used for all three
axes (the thesis gives no tangential value; isotropic is our documented assumption)."""


def default_k_n_per_m(robot_default_k_zz_n_m: float | None) -> float:
    """The stiffness of the default springs, N/m: a robot file's ``[defaults] k_zz`` when it
    gives one (``Robot.default_k_zz_n_m``), else :data:`ATHLETE_PNEUMATIC_K_N_PER_M`."""
    return ATHLETE_PNEUMATIC_K_N_PER_M if robot_default_k_zz_n_m is None \
        else float(robot_default_k_zz_n_m)


def kgf_per_mm_text(k_n_per_m: float) -> str:
    """``"4 kgf/mm"``: a stiffness (N/m) as the user-facing text (4 significant digits)."""
    return f"{k_n_per_m / (KGF_N * 1000.0):.4g} kgf/mm"


def _per_leg(values: float | np.ndarray, n_legs: int, name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    arr = np.broadcast_to(arr, (n_legs,)).copy() if arr.ndim == 0 else arr.copy()
    if arr.shape != (n_legs,):
        raise SpringsError(f"{name} must have one value per leg ({n_legs}), got shape {arr.shape}")
    bad = ~np.isfinite(arr) | (arr <= 0)
    if bad.any():
        leg = int(np.flatnonzero(bad)[0]) + 1
        raise SpringsError(
            f"{name} of leg {leg} is {arr[leg - 1]!r} N/m; stiffness must be finite and > 0"
        )
    return arr


@dataclass(frozen=True, eq=False)
class Springs:
    """Per-foot contact stiffness (all arrays (L,), N/m; ``f_break_n`` in N).

    ``k_zz2_n_per_m`` and ``f_break_n`` are both None (linear tires) or both given (two-stage).
    Build with :meth:`create` (validates) rather than the constructor.
    """

    k_xx_n_per_m: np.ndarray
    k_yy_n_per_m: np.ndarray
    k_zz_n_per_m: np.ndarray
    k_zz2_n_per_m: np.ndarray | None = None
    f_break_n: np.ndarray | None = None

    @property
    def n_legs(self) -> int:
        """Number of feet L."""
        return int(self.k_zz_n_per_m.shape[0])

    @property
    def model(self) -> str:
        """``"linear"`` or ``"two_stage"`` (the springs file's spelling)."""
        return "linear" if self.k_zz2_n_per_m is None else "two_stage"

    @classmethod
    def create(cls, n_legs: int, k_xx: float | np.ndarray, k_yy: float | np.ndarray,
               k_zz: float | np.ndarray, k_zz2: float | np.ndarray | None = None,
               f_break_n: float | np.ndarray | None = None) -> Springs:
        """Validated springs; scalars are broadcast to every leg. Raises SpringsError."""
        if (k_zz2 is None) != (f_break_n is None):
            raise SpringsError("a two-stage spring needs both k_zz2 and f_break_n")
        return cls(
            k_xx_n_per_m=_per_leg(k_xx, n_legs, "k_xx"),
            k_yy_n_per_m=_per_leg(k_yy, n_legs, "k_yy"),
            k_zz_n_per_m=_per_leg(k_zz, n_legs, "k_zz"),
            k_zz2_n_per_m=None if k_zz2 is None else _per_leg(k_zz2, n_legs, "k_zz2"),
            f_break_n=None if f_break_n is None else _per_leg(f_break_n, n_legs, "f_break_n"),
        )

    @classmethod
    def uniform(cls, n_legs: int, k_n_per_m: float = ATHLETE_PNEUMATIC_K_N_PER_M) -> Springs:
        """Equal isotropic springs on every foot (default: 4 kgf/mm pneumatic tires)."""
        return cls.create(n_legs, k_n_per_m, k_n_per_m, k_n_per_m)

    @classmethod
    def tweel(cls, n_legs: int) -> Springs:
        """Michelin Tweel (thesis 2.2.3): 7.5 kgf/mm to 500 kgf, then 40 kgf/mm; tangential
        stiffness taken equal to the first vertical stage (assumption)."""
        k1 = 7.5 * KGF_N * 1000.0
        return cls.create(n_legs, k1, k1, k1, k_zz2=40.0 * KGF_N * 1000.0,
                          f_break_n=500.0 * KGF_N)

    @property
    def break_compression_m(self) -> np.ndarray | None:
        """(L,) compression at which a two-stage tire's second stage takes over, m
        (f_break / k_zz); None for linear tires."""
        if self.k_zz2_n_per_m is None or self.f_break_n is None:
            return None
        return np.asarray(self.f_break_n / self.k_zz_n_per_m)

    def vertical_force(self, compression_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(f_z (..., L) N, tangent stiffness (..., L) N/m) at compression (..., L) m >= 0;
        zero force and zero stiffness where compression <= 0 (the foot is released)."""
        delta = np.maximum(compression_m, 0.0)
        k1 = self.k_zz_n_per_m
        d_break = self.break_compression_m
        if self.k_zz2_n_per_m is None or self.f_break_n is None or d_break is None:
            f = k1 * delta
            k = np.broadcast_to(k1, delta.shape)
        else:
            second = delta > d_break
            f = np.where(second, self.f_break_n + self.k_zz2_n_per_m * (delta - d_break),
                         k1 * delta)
            k = np.where(second, self.k_zz2_n_per_m, k1)
        touching = compression_m > 0
        return np.where(touching, f, 0.0), np.where(touching, k, 0.0)
