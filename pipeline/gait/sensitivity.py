"""Force-torque sensitivity and tolerable terrain of one pose (thesis ch. 5, eqs. 5.1-5.19).

In: per loaded foot: joint torques tau (C, n) N m at the nominal forces f (C, 3) N, contact
Jacobians J (C, 3, n) m/rad in {W}, tau_max (C, n) N m, the hip azimuth of each leg (C,) rad
(its {L_i} x axis), and spring constants k_z, k_x (C,) N/m. Out: :class:`Tolerances`.

Signs follow swaylab's convention (f = ground on robot, tau = tau_g - J^T f), so a change
delta f of one force component changes joint j's torque by -J_j . delta f (eq. 5.3's
sensitivity S%_ij = |J^T_ij| / tau_max,i, eq. 5.4).

* Normal force (eqs. 5.5-5.12): joint j saturates at |tau_j - J_zj delta| = tau_max,j; the
  tolerable increase of the leg is the smallest positive root over its joints, delta f_z*, and
  the critical normal force f_z* = f_z + delta f_z* (negative delta: already saturated).
* Bump (eq. 5.13): h_b* = delta f_z* / k_z.
* Tangential force (eqs. 5.14-5.19), along the leg's radial {L_i} x and lateral y axes: the
  root of smallest magnitude (either sign); the leg's tolerance is its smallest magnitude;
  footfall offset = delta f_x* / k_x (§5.3.6). ``delta_ft_n`` is min(|x|, |y|).
* Contact slope (§5.3.7): the contact force f is rotated by alpha toward +-{L_i} x or y
  (about the horizontal axis z x d); the tolerable slope is the smallest alpha at which a
  joint saturates
  (first crossing on a 0.5 deg grid up to 45 deg, linearly interpolated; inf if none).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAX_SLOPE_RAD = np.radians(45.0)


@dataclass(frozen=True)
class Tolerances:
    """Per loaded foot (C,): fz_critical_n, delta_fz_n, bump_m, delta_fx_n (radial),
    delta_fy_n (lateral), delta_ft_n, offset_m, slope_rad. Infinite where no joint saturates."""

    fz_critical_n: np.ndarray
    delta_fz_n: np.ndarray
    bump_m: np.ndarray
    delta_fx_n: np.ndarray
    delta_fy_n: np.ndarray
    delta_ft_n: np.ndarray
    offset_m: np.ndarray
    slope_rad: np.ndarray


def sensitivity(jac: np.ndarray, tau_max: np.ndarray) -> np.ndarray:
    """S% (C, n, 3) = |J^T| / tau_max (eq. 5.4), per N of f_x, f_y, f_z in {W}."""
    return np.abs(jac.transpose(0, 2, 1)) / tau_max[..., None]


def _roots(tau: np.ndarray, slope: np.ndarray, tau_max: np.ndarray) -> tuple[np.ndarray, ...]:
    """Roots delta of tau - slope * delta = +-tau_max, per joint (inf where slope = 0)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        r1 = (tau - tau_max) / slope
        r2 = (tau + tau_max) / slope
    bad = np.abs(slope) < 1e-12
    return np.where(bad, np.inf, r1), np.where(bad, np.inf, r2)


def tolerable_normal(tau: np.ndarray, jac: np.ndarray, tau_max: np.ndarray) -> np.ndarray:
    """(C,) delta f_z* (eqs. 5.8-5.12 with the sign convention of the module docstring)."""
    r1, r2 = _roots(tau, jac[:, 2, :], tau_max)
    saturated = np.abs(tau) > tau_max
    pos = np.where(r1 > 0, r1, np.inf)
    pos = np.minimum(pos, np.where(r2 > 0, r2, np.inf))
    nearest = np.minimum(np.abs(r1), np.abs(r2))
    per_joint = np.where(saturated, -nearest, pos)
    return per_joint.min(axis=1)


def tolerable_tangential(tau: np.ndarray, jac: np.ndarray, tau_max: np.ndarray,
                         direction: np.ndarray) -> np.ndarray:
    """(C,) |delta f_t*| along unit ``direction`` (C, 3) (eqs. 5.15-5.19)."""
    slope = np.einsum("cin,ci->cn", jac, direction)
    r1, r2 = _roots(tau, slope, tau_max)
    per_joint = np.minimum(np.abs(r1), np.abs(r2))
    return per_joint.min(axis=1)


def _max_ratio_tilted(tau0: np.ndarray, jac: np.ndarray, tau_max: np.ndarray, f: np.ndarray,
                      d: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """(C, A) max ratio when each foot's force f (C, 3) is rotated by alpha (A,) about the
    horizontal axis z x d, i.e. tilted toward the unit horizontal direction d (C, 3)."""
    axis = np.stack([-d[:, 1], d[:, 0], np.zeros(len(d))], axis=1)  # z x d
    ca, sa = np.cos(alpha)[None, :, None], np.sin(alpha)[None, :, None]
    k_f = np.cross(axis, f)[:, None, :]
    k_dot = np.einsum("ci,ci->c", axis, f)[:, None, None] * axis[:, None, :]
    new = f[:, None, :] * ca + k_f * sa + k_dot * (1.0 - ca)
    delta = new - f[:, None, :]
    tau = tau0[:, None, :] - np.einsum("cin,cai->can", jac, delta)
    return (np.abs(tau) / tau_max[:, None, :]).max(axis=2)


def tolerable_slope(tau: np.ndarray, jac: np.ndarray, tau_max: np.ndarray, f: np.ndarray,
                    radial: np.ndarray) -> np.ndarray:
    """(C,) smallest contact slope (rad) toward +-radial or +-lateral that saturates a joint."""
    lateral = np.stack([-radial[:, 1], radial[:, 0], np.zeros(len(radial))], axis=1)
    grid = np.linspace(0.0, MAX_SLOPE_RAD, 91)
    best = np.full(len(tau), np.inf)
    rows = np.arange(len(tau))
    for d in (radial, -radial, lateral, -lateral):
        ratio = _max_ratio_tilted(tau, jac, tau_max, f, d, grid)
        over = ratio >= 1.0
        k = np.argmax(over, axis=1)
        hit = over.any(axis=1)
        km = np.maximum(k - 1, 0)
        r0, r1 = ratio[rows, km], ratio[rows, k]
        with np.errstate(divide="ignore", invalid="ignore"):
            frac = np.where(k > 0, (1.0 - r0) / (r1 - r0), 0.0)
        alpha = grid[km] + np.clip(frac, 0.0, 1.0) * (grid[k] - grid[km])
        best = np.minimum(best, np.where(hit, alpha, np.inf))
    return best


def tolerances(tau: np.ndarray, f: np.ndarray, jac: np.ndarray, tau_max: np.ndarray,
               azimuth_rad: np.ndarray, k_z: np.ndarray, k_x: np.ndarray) -> Tolerances:
    """All chapter-5 tolerances of the loaded feet of one pose (module docstring)."""
    radial = np.stack([np.cos(azimuth_rad), np.sin(azimuth_rad), np.zeros_like(azimuth_rad)], 1)
    lateral = np.stack([-radial[:, 1], radial[:, 0], np.zeros(len(radial))], axis=1)
    dfz = tolerable_normal(tau, jac, tau_max)
    dfx = tolerable_tangential(tau, jac, tau_max, radial)
    dfy = tolerable_tangential(tau, jac, tau_max, lateral)
    dft = np.minimum(dfx, dfy)
    return Tolerances(fz_critical_n=f[:, 2] + dfz, delta_fz_n=dfz, bump_m=dfz / k_z,
                      delta_fx_n=dfx, delta_fy_n=dfy, delta_ft_n=dft, offset_m=dft / k_x,
                      slope_rad=tolerable_slope(tau, jac, tau_max, f, radial))
