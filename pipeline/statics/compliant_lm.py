"""Per-sample reference solver of the spring-mass model with Levenberg-Marquardt.

In/out as :func:`pipeline.statics.compliant.solve_compliant`, one sample at a time, solved
with ``scipy.optimize.least_squares(method="lm")`` -- the thesis' own numerical method for
eqs. 2.5-2.14 (section 2.2.2). It exists to cross-check the batched Newton solver and as the
"obvious alternative" of ``benchmarks/bench_statics.py``; it is slow (a Python call per
sample) and not used on any hot path.

Unknowns: the body displacement about the centre of mass, translation d (3) m and rotation
vector theta (3) rad. Residuals: the six balance equations (2.5-2.6), forces in N and
moments in N m; the force law is the shared :func:`~pipeline.statics.compliant.foot_forces`.
Jacobian: SciPy's finite differences (``jacobian="2-point"``, the default) or the exact one
(``"analytic"``): the batched kernel's Jacobian with respect to a left rotation increment
(:func:`~pipeline.statics.compliant.balance_residual_jacobian`) times the left Jacobian of
SO(3), J_l(theta) = I + (1 - cos t)/t^2 [theta]x + (t - sin t)/t^3 [theta]x^2, t = |theta|.
Tolerances: ``tol`` is passed as LM's xtol, ftol and gtol (the default 1e-15 runs LM to
machine precision; the benchmark picks the loosest that matches the batched solver's accuracy).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from pipeline.statics.compliant import balance_residual_jacobian, foot_forces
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


def left_jacobian_so3(theta: np.ndarray) -> np.ndarray:
    """(3, 3) left Jacobian of SO(3) at rotation vector ``theta`` (3,) rad (module docstring):
    the left increment of exp(theta) per unit change of theta."""
    t = float(np.linalg.norm(theta))
    k = np.array([[0.0, -theta[2], theta[1]], [theta[2], 0.0, -theta[0]],
                  [-theta[1], theta[0], 0.0]])
    if t < 1e-8:
        return np.eye(3) + 0.5 * k
    return np.eye(3) + (1 - np.cos(t)) / t**2 * k + (t - np.sin(t)) / t**3 * (k @ k)


def spring_jacobian(u: np.ndarray, rho0: np.ndarray, lift: np.ndarray, springs: Springs,
                    weight_n: float) -> np.ndarray:
    """(6, 6) exact Jacobian of :func:`spring_residual` with respect to u = (d, theta)."""
    rot = Rotation.from_rotvec(u[3:]).as_matrix()
    _, jac = balance_residual_jacobian(u[None, :3], rot[None], np.ascontiguousarray(
        rho0.T[:, None, :]), lift[None], springs, np.array([weight_n]))
    out = jac[0].copy()
    out[:, 3:] = out[:, 3:] @ left_jacobian_so3(u[3:])
    return out


def solve_compliant_lm(contact_world_m: np.ndarray, com_world_m: np.ndarray, weight_n: float,
                       springs: Springs, lift_m: np.ndarray | None = None, *,
                       tol: float = 1e-15, jacobian: str = "2-point"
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
        jac: object = spring_jacobian if jacobian == "analytic" else "2-point"
        sol = least_squares(spring_residual, u0, jac=jac, method="lm",
                            xtol=tol, ftol=tol, gtol=tol,
                            args=(rho0, lift[i], springs, weight_n))
        u = sol.x
        rot = Rotation.from_rotvec(u[3:]).as_matrix()
        forces[i] = foot_forces(u[:3] + rho0 @ rot.T - rho0, lift[i], springs)[0]
        sag[i] = u
    return forces, sag
