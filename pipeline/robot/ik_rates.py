"""The exact derivative of the closed-form leg IK (for the sway optimiser, thesis §4.4).

In: the leg frames of K leg instances at a body pose (:class:`~pipeline.robot.kinematics_rates.
LegFrames`: joint origins and axes (K, 6, 3), foot points (K, 3), {W}, m), D body twists
``v``, ``omega`` (D, 3) (m/s, rad/s), and the knee reach measures c2 (K,) of
:func:`pipeline.robot.ik.branch_ik`. Out: the joint rates (D, K, 6) rad/s that keep every
contact target fixed in {W} while the body moves, and the rates (D, K) of c2.

Implicit derivative: the IK conditions are F(q, pose) = [o_ankle - a*, (u_foot)_x, (u_foot)_y,
q_AR - q_AR,ref] = 0 with a* the ankle target (fixed in {W}) and u_foot the foot-link direction.
Then dF/dq qdot = -dF/dpose (v, omega): rows 0-2 use a_k x (o_ankle - o_k), rows 3-4
(a_k x u_foot)_xy, row 5 selects AR; the right-hand side is the body-point velocity of o_ankle and
(omega x u_foot)_xy (the thesis' leg Jacobian relation J dq = -d contact / d offset, §4.4).

Legs without the closed form have their own exact rates and reach measure in
:mod:`pipeline.robot.ik_numeric_rates` (the step problem picks by
:func:`pipeline.robot.ik.has_closed_form`).
"""

from __future__ import annotations

import numpy as np

from pipeline.robot.kinematics import cross3, cross_matrices
from pipeline.robot.kinematics_rates import LegFrames
from pipeline.robot.model import Robot

STRETCHED_C2 = 1.0 - 1e-4
"""Instances with |c2| beyond this (knee at or past full stretch: an unreachable, clipped
target) get zero joint rates: their implicit derivative is singular. The reach constraint's
rate does not need them (the hip-yaw rate moves the hip-pitch origin perpendicular to the
ankle's vertical plane), and the feasible region (c2 <= 0.98) is unaffected."""


def ik_rates(fr: LegFrames, v: np.ndarray, omega: np.ndarray,
             c2: np.ndarray | None = None) -> np.ndarray:
    """(D, K, 6) joint rates keeping every contact target fixed while the body moves with the
    twists ``v``, ``omega`` (D, 3) (module docstring); zero for stretched instances (c2)."""
    out = _ik_rates(fr, v, omega)
    if c2 is not None:
        out[:, np.abs(c2) > STRETCHED_C2] = 0.0
    return out


def _ik_rates(fr: LegFrames, v: np.ndarray, omega: np.ndarray) -> np.ndarray:
    o = fr.origins  # (K, 6, 3)
    a = fr.axes
    ankle = o[:, 4]
    u_f = fr.foot - o[:, 5]
    u_f = u_f / np.linalg.norm(u_f, axis=1, keepdims=True)
    k_count = len(o)
    mat = np.zeros((k_count, 6, 6))
    mat[:, 0:3, 0:4] = cross3(a[:, :4], (ankle[:, None, :] - o[:, :4])).transpose(0, 2, 1)
    mat[:, 3:5, :] = cross3(a, u_f[:, None, :]).transpose(0, 2, 1)[:, :2, :]
    mat[:, 5, 5] = 1.0
    rhs = np.zeros((len(v), k_count, 6))
    omega_t = cross_matrices(omega).transpose(0, 2, 1)  # x @ omega_t[d] = omega_d x x
    rhs[:, :, 0:3] = v[:, None, :] + (ankle - fr.base_pos) @ omega_t
    rhs[:, :, 3:5] = (u_f @ omega_t)[..., :2]
    try:
        # K systems, each with its D right-hand sides
        return np.linalg.solve(mat, -rhs.transpose(1, 2, 0)).transpose(2, 0, 1)
    except np.linalg.LinAlgError:
        # a stretched knee (an unreachable trial target, clipped): least-squares rates; the
        # reach constraint, not these rates, then steers the optimiser back
        pinv = np.linalg.pinv(mat, rcond=1e-10)
        return -np.einsum("kij,dkj->dki", pinv, rhs)


def reach_rates(robot: Robot, fr: LegFrames, d_origins: np.ndarray,
                ankle_target: np.ndarray) -> np.ndarray:
    """(D, K) rate of c2 with the ankle target fixed in {W}: d|a* - o_HP|^2 / (2 l1 l2)."""
    l1 = robot.placement_pos_m[fr.leg_index, 2, 0]
    l2 = robot.placement_pos_m[fr.leg_index, 4, 0]
    rel = ankle_target - fr.origins[:, 1]
    d_origins_hp = d_origins[:, :, 1]
    return -2.0 * np.einsum("ki,dki->dk", rel, d_origins_hp) / (2.0 * l1 * l2)
