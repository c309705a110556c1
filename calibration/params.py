"""The fitted parameter vector: which spring constants (and nuisances) a fit estimates.

In: the number of feet L and the parameter groups asked for. Out: a :class:`Layout` that maps
a parameter vector theta (P,) to :class:`~pipeline.statics.springs.Springs` and the IMU
mounting rotation, and names every entry.

Stiffnesses are fitted as natural logarithms (theta = ln(k / (N/m))): positive by
construction, and the Jacobian columns are relative sensitivities (d m / d ln k = k dm/dk),
which keeps the least-squares problem well scaled. Groups, in this order:
  k_zz  (L)  per-foot vertical stiffness (the first stage of a two-stage tire);
  k_t   (L)  per-foot tangential stiffness k_xx = k_yy (only when fitted; otherwise
             k_xx = k_yy = k_zz, the springs file's isotropic default);
  k_zz2 (1)  second vertical stage, shared by every foot (two-stage model only);
  f_break (1) load at which the second stage takes over, N, shared (two-stage only);
  imu_mount (3) rotation vector (rad) of the IMU frame in {R}, which also absorbs the
             ground's absolute tilt (IMU-only mode).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.statics.springs import Springs


@dataclass(frozen=True)
class Layout:
    """Parameter groups of one fit (see module docstring)."""

    n_legs: int
    tangential: bool = False
    two_stage: bool = False
    imu_mount: bool = False

    @property
    def names(self) -> list[str]:
        """(P,) parameter names, e.g. ``k_zz[leg1]``, ``imu_mount_z``."""
        legs = range(1, self.n_legs + 1)
        out = [f"k_zz[leg{i}]" for i in legs]
        if self.tangential:
            out += [f"k_t[leg{i}]" for i in legs]
        if self.two_stage:
            out += ["k_zz2", "f_break"]
        if self.imu_mount:
            out += ["imu_mount_x", "imu_mount_y", "imu_mount_z"]
        return out

    @property
    def size(self) -> int:
        """P, the number of parameters."""
        return len(self.names)

    @property
    def n_springs(self) -> int:
        """Parameters that change the springs (the rest are measurement nuisances)."""
        return self.size - (3 if self.imu_mount else 0)

    @property
    def k_zz_slice(self) -> slice:
        """Rows of k_zz in theta."""
        return slice(0, self.n_legs)

    @property
    def k_t_slice(self) -> slice | None:
        """Rows of k_t in theta (None when not fitted)."""
        return slice(self.n_legs, 2 * self.n_legs) if self.tangential else None

    def springs(self, theta: np.ndarray) -> Springs:
        """The springs of parameter vector ``theta`` (P,)."""
        k = np.exp(theta[: self.n_springs])
        kzz = k[: self.n_legs]
        kt = k[self.n_legs: 2 * self.n_legs] if self.tangential else kzz
        if self.two_stage:
            return Springs.create(self.n_legs, kt, kt, kzz, k_zz2=k[-2], f_break_n=k[-1])
        return Springs.create(self.n_legs, kt, kt, kzz)

    def mount_rotvec(self, theta: np.ndarray) -> np.ndarray:
        """(3,) IMU mounting rotation vector, rad (zeros without the group)."""
        return np.asarray(theta[-3:], float) if self.imu_mount else np.zeros(3)

    def initial(self, springs: Springs, mount_rotvec_rad: np.ndarray | None = None
                ) -> np.ndarray:
        """theta (P,) of starting ``springs`` (tangential from k_xx) and IMU mounting
        ``mount_rotvec_rad`` (3,) rad (default zero: the IMU frame is {R})."""
        parts = [np.log(springs.k_zz_n_per_m)]
        if self.tangential:
            parts.append(np.log(springs.k_xx_n_per_m))
        if self.two_stage:
            k2 = springs.k_zz2_n_per_m
            fb = springs.f_break_n
            parts.append(np.log([float(np.mean(k2)) if k2 is not None else
                                 5.0 * float(np.mean(springs.k_zz_n_per_m)),
                                 float(np.mean(fb)) if fb is not None else 5000.0]))
        if self.imu_mount:
            parts.append(np.zeros(3) if mount_rotvec_rad is None
                         else np.asarray(mount_rotvec_rad, dtype=float))
        return np.concatenate(parts)
