"""Per-sample reference solver of the spring-mass model with Levenberg-Marquardt.

In/out as :func:`pipeline.statics.compliant.solve_compliant`, one sample at a time, solved
with ``scipy.optimize.least_squares(method="lm")`` -- the thesis' own numerical method for
eqs. 2.5-2.14 (section 2.2.2). It exists to cross-check the batched Newton solver and as the
"obvious alternative" of ``benchmarks/bench_statics.py``; it is slow (a Python call per
sample) and not used on any hot path.

Unknowns: the body displacement about the centre of mass, translation d (3) m and rotation
vector theta (3) rad. Residuals: the six balance equations (2.5-2.6), forces in N and
moments in N m; the force law is the shared :func:`~pipeline.statics.compliant.foot_forces`.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from pipeline.statics.compliant import foot_forces
from pipeline.statics.springs import Springs


def spring_residual(u: np.ndarray, rho0: np.ndarray, lift: np.ndarray, springs: Springs,
                    weight_n: float) -> np.ndarray:
    """Balance residual (6,) at displacement ``u`` = (d, theta) for one sample.

    ``rho0`` (L, 3): contact points relative to the CoM before sag, m; ``lift`` (L,) m.
    """
    rot = Rotation.from_rotvec(u[3:]).as_matrix()
    rho = rho0 @ rot.T
    f = foot_forces(u[:3] + rho - rho0, lift, springs)[0]
    total = f.sum(axis=0) + np.array([0.0, 0.0, -weight_n])
    return np.concatenate([total, np.cross(rho, f).sum(axis=0)])


def solve_compliant_lm(contact_world_m: np.ndarray, com_world_m: np.ndarray, weight_n: float,
                       springs: Springs, lift_m: np.ndarray | None = None
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Forces (N, L, 3) N and sag (N, 6) = (d m, theta rad) by LM, one sample per call."""
    p = np.asarray(contact_world_m, dtype=float)
    c = np.asarray(com_world_m, dtype=float)
    lift = np.zeros(p.shape[:2]) if lift_m is None else np.broadcast_to(lift_m, p.shape[:2])
    forces = np.zeros_like(p)
    sag = np.zeros((len(p), 6))
    for i in range(len(p)):
        rho0 = p[i] - c[i]
        u0 = np.array([0.0, 0.0, -weight_n / springs.k_zz_n_per_m.sum(), 0.0, 0.0, 0.0])
        sol = least_squares(spring_residual, u0, method="lm", xtol=1e-15, ftol=1e-15,
                            gtol=1e-15, args=(rho0, lift[i], springs, weight_n))
        u = sol.x
        rot = Rotation.from_rotvec(u[3:]).as_matrix()
        forces[i] = foot_forces(u[:3] + rho0 @ rot.T - rho0, lift[i], springs)[0]
        sag[i] = u
    return forces, sag
