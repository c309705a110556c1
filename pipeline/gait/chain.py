"""Forward kinematics of leg instances and its first-order variation (for analytic gradients).

In: a :class:`~pipeline.robot.model.Robot`, one base pose (7,) (x y z qx qy qz qw of {R} in
{W}), joint angles (K, n) rad of K *leg instances* and ``leg_index`` (K,) 0-based: which robot
leg each instance is (the same leg may appear several times, e.g. a stepping leg at its lift and
drop waypoints). Out: :class:`ChainFrames` (joint origins and axes, link centres of mass, wheel
centres and tire contact points, all in {W}, m) and, for D directions of motion given as a body
twist (v, omega) (D, 3) + joint rates (D, K, n), the rates of all those quantities
(:func:`chain_rates`), from which :mod:`pipeline.gait.gradients` builds exact derivatives of
torques and forces.

The kernel repeats :mod:`pipeline.robot.kinematics` (same conventions: contact point = wheel
centre minus the wheel radius along world z; link k's body is moved by joint k) but keeps the link
centres of mass, which the variation of gravity torques needs; ``tests/gait`` checks it against
:func:`~pipeline.robot.kinematics.leg_kinematics`.

Rates. With W_k = sum_{j<k} qdot_j a_j and M_k = sum_{j<k} qdot_j (a_j x o_j):
    d o_k = v + omega x (o_k - p_b) + W_k x o_k - M_k,     d a_k = (omega + W_k) x a_k,
and a point rigidly attached to link k (its CoM, or the wheel centre for the last link) uses the
inclusive sums W_{k+1}, M_{k+1}.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.robot.model import Robot
from pipeline.robot.rotations import rotation_matrices_about


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Broadcast cross product over the last axis (3,), faster than ``np.cross`` for small
    arrays (the SQP evaluates it thousands of times)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


@dataclass(frozen=True)
class ChainFrames:
    """Frames of K leg instances at one base pose; all in {W}.

    base_pos (3,) m; base_rot (3, 3) {R} -> {W}; origins, axes, link_com (K, n, 3);
    foot (K, 3) wheel centres, contact (K, 3) tire contact points (m); leg_index (K,).
    """

    base_pos: np.ndarray
    base_rot: np.ndarray
    origins: np.ndarray
    axes: np.ndarray
    link_com: np.ndarray
    foot: np.ndarray
    contact: np.ndarray
    leg_index: np.ndarray


@dataclass(frozen=True)
class ChainRates:
    """Rates along D directions: d_origins, d_axes, d_link_com (D, K, n, 3); d_foot,
    d_contact (D, K, 3); d_base_point(x) for body-fixed points is v + omega x (x - p_b)."""

    d_origins: np.ndarray
    d_axes: np.ndarray
    d_link_com: np.ndarray
    d_foot: np.ndarray
    d_contact: np.ndarray


def chain_frames(robot: Robot, base_pose: np.ndarray, q_legs: np.ndarray,
                 leg_index: np.ndarray) -> ChainFrames:
    """Forward kinematics of K leg instances (see module docstring)."""
    li = np.asarray(leg_index, dtype=int)
    q = np.asarray(q_legs, dtype=float).reshape(len(li), robot.joints_per_leg)
    p_b = np.asarray(base_pose[:3], dtype=float)
    r_b = Rotation.from_quat(base_pose[3:]).as_matrix()
    k_n = robot.joints_per_leg
    rot = np.broadcast_to(r_b, (len(li), 3, 3))
    pos = np.broadcast_to(p_b, (len(li), 3))
    origins = np.empty((len(li), k_n, 3))
    axes = np.empty((len(li), k_n, 3))
    coms = np.empty((len(li), k_n, 3))
    for k in range(k_n):
        pos = pos + np.einsum("lij,lj->li", rot, robot.placement_pos_m[li, k])
        rot = np.einsum("lij,ljk->lik", rot, robot.placement_rot[li, k])
        axes[:, k] = np.einsum("lij,lj->li", rot, robot.axis[li, k])
        origins[:, k] = pos
        rot = rot @ rotation_matrices_about(robot.axis[li, k], q[:, k])
        coms[:, k] = pos + np.einsum("lij,lj->li", rot, robot.link_com_m[li, k])
    foot = pos + np.einsum("lij,lj->li", rot, robot.foot_pos_m[li])
    contact = foot.copy()
    contact[:, 2] -= robot.wheel_radius_m
    return ChainFrames(base_pos=p_b, base_rot=r_b, origins=origins, axes=axes, link_com=coms,
                       foot=foot, contact=contact, leg_index=li)


def chain_rates(fr: ChainFrames, v: np.ndarray, omega: np.ndarray, qdot: np.ndarray
                ) -> ChainRates:
    """Rates of every frame quantity along D directions.

    ``v``, ``omega`` (D, 3): velocity of the body origin and body angular velocity ({W});
    ``qdot`` (D, K, n) joint rates (rad per unit of the direction's parameter).
    """
    w_j = qdot[..., None] * fr.axes[None]  # (D, K, n, 3)
    m_j = qdot[..., None] * cross3(fr.axes, fr.origins)[None]
    zeros = np.zeros_like(w_j[:, :, :1])
    w_excl = np.concatenate([zeros, np.cumsum(w_j, axis=2)[:, :, :-1]], axis=2)
    m_excl = np.concatenate([zeros, np.cumsum(m_j, axis=2)[:, :, :-1]], axis=2)
    w_incl = np.cumsum(w_j, axis=2)
    m_incl = np.cumsum(m_j, axis=2)
    vb = v[:, None, None, :]
    wb = omega[:, None, None, :]

    def body_point(x: np.ndarray) -> np.ndarray:
        return vb + cross3(wb, x[None] - fr.base_pos)

    d_orig = body_point(fr.origins) + cross3(w_excl, fr.origins[None]) - m_excl
    d_axes = cross3(wb + w_excl, fr.axes[None])
    d_com = body_point(fr.link_com) + cross3(w_incl, fr.link_com[None]) - m_incl
    foot = fr.foot[:, None, :]
    d_foot = (body_point(foot) + cross3(w_incl[:, :, -1:], foot[None]) - m_incl[:, :, -1:]
              )[:, :, 0]
    return ChainRates(d_origins=d_orig, d_axes=d_axes, d_link_com=d_com, d_foot=d_foot,
                      d_contact=d_foot.copy())


def body_point_rate(fr: ChainFrames, v: np.ndarray, omega: np.ndarray, x: np.ndarray
                    ) -> np.ndarray:
    """(D, 3) rate of a body-fixed point ``x`` (3,) in {W}."""
    return v + cross3(omega, x - fr.base_pos)


def gravity_torques(robot: Robot, fr: ChainFrames) -> np.ndarray:
    """(K, n) tau_grav = -a_k . (S_k x g), S_k the first moment of the distal links about o_k."""
    from pipeline.robot.model import GRAVITY_WORLD_M_S2

    m = robot.link_mass_kg[fr.leg_index]  # (K, n)
    mx = np.cumsum((m[..., None] * fr.link_com)[:, ::-1], axis=1)[:, ::-1]
    mu = np.cumsum(m[:, ::-1], axis=1)[:, ::-1]
    s = mx - mu[..., None] * fr.origins
    return -np.einsum("kni,kni->kn", fr.axes, cross3(s, GRAVITY_WORLD_M_S2))


def gravity_torque_rates(robot: Robot, fr: ChainFrames, rt: ChainRates) -> np.ndarray:
    """(D, K, n) rates of :func:`gravity_torques`."""
    from pipeline.robot.model import GRAVITY_WORLD_M_S2

    g = GRAVITY_WORLD_M_S2
    m = robot.link_mass_kg[fr.leg_index]
    mx = np.cumsum((m[..., None] * fr.link_com)[:, ::-1], axis=1)[:, ::-1]
    mu = np.cumsum(m[:, ::-1], axis=1)[:, ::-1]
    s = mx - mu[..., None] * fr.origins
    d_mx = np.cumsum((m[None, ..., None] * rt.d_link_com)[:, :, ::-1], axis=2)[:, :, ::-1]
    d_s = d_mx - mu[None, ..., None] * rt.d_origins
    return -(np.einsum("dkni,kni->dkn", rt.d_axes, cross3(s, g))
             + np.einsum("kni,dkni->dkn", fr.axes, cross3(d_s, g)))


def contact_jacobian(fr: ChainFrames) -> np.ndarray:
    """(K, 3, n) d contact / d q_leg: column k = a_k x (p_contact - o_k)."""
    return cross3(fr.axes, fr.contact[:, None, :] - fr.origins).transpose(0, 2, 1)


def contact_jacobian_rates(fr: ChainFrames, rt: ChainRates) -> np.ndarray:
    """(D, K, 3, n) rates of :func:`contact_jacobian`."""
    lever = fr.contact[:, None, :] - fr.origins
    d_lever = rt.d_contact[:, :, None, :] - rt.d_origins
    d = cross3(rt.d_axes, lever[None]) + cross3(fr.axes[None], d_lever)
    return d.transpose(0, 1, 3, 2)


def robot_com(robot: Robot, fr: ChainFrames, legs: np.ndarray) -> np.ndarray:
    """(3,) whole-robot CoM in {W} using the instances ``legs`` (indices into K, one per robot
    leg, in leg order) plus chassis and payload."""
    m = robot.link_mass_kg[fr.leg_index[legs]]
    leg_moment = np.einsum("kn,kni->i", m, fr.link_com[legs])
    base = fr.base_pos + fr.base_rot @ robot.base_com_m
    pay = fr.base_pos + fr.base_rot @ robot.payload_com_base_m
    return (robot.base_mass_kg * base + robot.payload_kg * pay + leg_moment) / robot.total_mass_kg


def robot_com_rate(robot: Robot, fr: ChainFrames, rt: ChainRates, v: np.ndarray,
                   omega: np.ndarray, legs: np.ndarray) -> np.ndarray:
    """(D, 3) rate of :func:`robot_com`."""
    m = robot.link_mass_kg[fr.leg_index[legs]]
    leg = np.einsum("kn,dkni->di", m, rt.d_link_com[:, legs])
    base = body_point_rate(fr, v, omega, fr.base_pos + fr.base_rot @ robot.base_com_m)
    pay = body_point_rate(fr, v, omega, fr.base_pos + fr.base_rot @ robot.payload_com_base_m)
    return (robot.base_mass_kg * base + robot.payload_kg * pay + leg) / robot.total_mass_kg
