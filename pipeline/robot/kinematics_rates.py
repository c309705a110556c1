"""Leg-instance kinematics of one body pose and its first-order rates (for analytic gradients).

In: a :class:`~pipeline.robot.model.Robot`, one base pose (7,) (x y z qx qy qz qw of {R} in
{W}), joint angles (K, n) rad of K *leg instances* and ``leg_index`` (K,) 0-based: which robot
leg each instance is (the first L instances must be the legs in order: they make the
whole-robot CoM; later ones may repeat a leg, e.g. a stepping leg at its lift and drop
waypoints). Out: :class:`LegFrames` from the one batched kernel of
:mod:`pipeline.robot.kinematics` (joint origins and axes, link centres of mass, wheel centres,
tire contact points, contact Jacobians, gravity torques and the CoM, all in {W}) and, for D
directions of motion given as a body twist (v, omega) (D, 3) + joint rates (D, K, n), the rates
of all those quantities (:func:`frame_rates`, :func:`gravity_torque_rates`,
:func:`contact_jacobian_rates`, :func:`robot_com_rate`), from which the sway optimiser
(:mod:`pipeline.gait.stepproblem`) builds exact derivatives of torques and forces.

Rates (conventions of :mod:`pipeline.robot.kinematics`: link k's body is moved by joint k).
With W_k = sum_{j<k} qdot_j a_j and M_k = sum_{j<k} qdot_j (a_j x o_j):
    d o_k = v + omega x (o_k - p_b) + W_k x o_k - M_k,     d a_k = (omega + W_k) x a_k,
and a point rigidly attached to link k (its CoM, or the wheel centre for the last link) uses the
inclusive sums W_{k+1}, M_{k+1}. Gravity torque tau_g,k = -a_k . (S_k x g), S_k the first
moment of the distal links about o_k (thesis eq. 2.19's tau_grav), is differentiated by the
product rule; the contact Jacobian column a_k x (p_c - o_k) likewise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.robot.kinematics import chunk_kernel, cross3
from pipeline.robot.kinematics_one import quat_matrix
from pipeline.robot.model import GRAVITY_WORLD_M_S2, Robot
from pipeline.robot.rotations import check_base_pose


@dataclass(frozen=True)
class LegFrames:
    """Frames of K leg instances at one base pose; all in {W}.

    base_pos (3,) m; base_rot (3, 3) {R} -> {W}; origins, axes, link_com (K, n, 3);
    foot (K, 3) wheel centres, contact (K, 3) tire contact points (m); leg_index (K,);
    jacobian (K, 3, n) m/rad; gravity_torque (K, n) N m; com (3,) m whole robot.
    """

    base_pos: np.ndarray
    base_rot: np.ndarray
    origins: np.ndarray
    axes: np.ndarray
    link_com: np.ndarray
    foot: np.ndarray
    contact: np.ndarray
    leg_index: np.ndarray
    jacobian: np.ndarray
    gravity_torque: np.ndarray
    com: np.ndarray


@dataclass(frozen=True)
class FrameRates:
    """Rates along D directions: d_origins, d_axes, d_link_com (D, K, n, 3); d_foot,
    d_contact (D, K, 3)."""

    d_origins: np.ndarray
    d_axes: np.ndarray
    d_link_com: np.ndarray
    d_foot: np.ndarray
    d_contact: np.ndarray


def leg_frames(robot: Robot, base_pose: np.ndarray, q_legs: np.ndarray,
               leg_index: np.ndarray) -> LegFrames:
    """Kinematics of K leg instances at one base pose (module docstring)."""
    pose = check_base_pose(base_pose)
    return frames_at(robot, pose[0], q_legs, np.asarray(leg_index, dtype=int))


def frames_at(robot: Robot, pose: np.ndarray, q_legs: np.ndarray, leg_index: np.ndarray
              ) -> LegFrames:
    """:func:`leg_frames` of an already-checked pose (7,) (unit quaternion), angles (K, n) rad
    and 0-based ``leg_index`` (K,) int: the one-pose kernel, no input checks."""
    o = chunk_kernel(robot, pose[None], q_legs.reshape(1, -1), True, True, True,
                     leg_index=leg_index)
    return LegFrames(base_pos=pose[:3], base_rot=quat_matrix(pose[3:]),
                     origins=o["origins"][0], axes=o["axes"][0], link_com=o["link_com"][0],
                     foot=o["foot"][0], contact=o["contact"][0], leg_index=leg_index,
                     jacobian=o["jac"][0], gravity_torque=o["grav"][0], com=o["com"][0])


def frame_rates(fr: LegFrames, v: np.ndarray, omega: np.ndarray, qdot: np.ndarray
                ) -> FrameRates:
    """Rates of every frame quantity along D directions.

    ``v``, ``omega`` (D, 3): velocity of the body origin and body angular velocity ({W});
    ``qdot`` (D, K, n) joint rates (rad per unit of the direction's parameter).
    """
    w_j = qdot[..., None] * fr.axes[None]  # (D, K, n, 3)
    m_j = qdot[..., None] * cross3(fr.axes, fr.origins)[None]
    w_incl = np.cumsum(w_j, axis=2)
    m_incl = np.cumsum(m_j, axis=2)
    d_count, k_count, n = qdot.shape
    # every moving point at once: the joint origins (exclusive sums), the link CoMs and the
    # wheel centre (inclusive sums), (K, 2n + 1, 3)
    pts = np.concatenate([fr.origins, fr.link_com, fr.foot[:, None, :]], axis=1)
    w_pts = np.empty((d_count, k_count, 2 * n + 1, 3))
    m_pts = np.empty_like(w_pts)
    for sums, out in ((w_incl, w_pts), (m_incl, m_pts)):
        out[:, :, 0] = 0.0
        out[:, :, 1:n] = sums[:, :, :-1]
        out[:, :, n:2 * n] = sums
        out[:, :, 2 * n] = sums[:, :, -1]
    vb = v[:, None, None, :]
    wb = omega[:, None, None, :]
    d_pts = vb + cross3(wb, pts[None] - fr.base_pos) + cross3(w_pts, pts[None]) - m_pts
    d_axes = cross3(wb + w_pts[:, :, :n], fr.axes[None])
    d_foot = d_pts[:, :, 2 * n]
    return FrameRates(d_origins=d_pts[:, :, :n], d_axes=d_axes, d_link_com=d_pts[:, :, n:2 * n],
                      d_foot=d_foot, d_contact=d_foot.copy())


def body_point_rate(fr: LegFrames, v: np.ndarray, omega: np.ndarray, x: np.ndarray
                    ) -> np.ndarray:
    """(D, 3) rate of a body-fixed point ``x`` (3,) in {W}."""
    return v + cross3(omega, x - fr.base_pos)


def gravity_torque_rates(robot: Robot, fr: LegFrames, rt: FrameRates) -> np.ndarray:
    """(D, K, n) rates of the gravity torques ``fr.gravity_torque``."""
    g = GRAVITY_WORLD_M_S2
    m = robot.link_mass_kg[fr.leg_index]
    mx = np.cumsum((m[..., None] * fr.link_com)[:, ::-1], axis=1)[:, ::-1]
    mu = np.cumsum(m[:, ::-1], axis=1)[:, ::-1]
    s = mx - mu[..., None] * fr.origins
    d_mx = np.cumsum((m[None, ..., None] * rt.d_link_com)[:, :, ::-1], axis=2)[:, :, ::-1]
    d_s = d_mx - mu[None, ..., None] * rt.d_origins
    g_cross = _right_cross(g)  # x @ g_cross = x x g
    return -(np.einsum("dkni,kni->dkn", rt.d_axes, s @ g_cross)
             + np.einsum("kni,dkni->dkn", fr.axes, d_s @ g_cross))


def _right_cross(g: np.ndarray) -> np.ndarray:
    """(3, 3) X with x @ X = x x g for any x (3,): X = [g]x, the cross-product matrix."""
    return np.array([[0.0, -g[2], g[1]], [g[2], 0.0, -g[0]], [-g[1], g[0], 0.0]])


def contact_jacobian_rates(fr: LegFrames, rt: FrameRates) -> np.ndarray:
    """(D, K, 3, n) rates of the contact Jacobians ``fr.jacobian``."""
    lever = fr.contact[:, None, :] - fr.origins
    d_lever = rt.d_contact[:, :, None, :] - rt.d_origins
    d = cross3(rt.d_axes, lever[None]) + cross3(fr.axes[None], d_lever)
    return d.transpose(0, 1, 3, 2)


def robot_com_rate(robot: Robot, fr: LegFrames, rt: FrameRates, v: np.ndarray,
                   omega: np.ndarray) -> np.ndarray:
    """(D, 3) rate of the whole-robot CoM ``fr.com`` (first L instances, chassis, payload)."""
    legs = np.arange(robot.n_legs)
    m = robot.link_mass_kg
    leg = np.einsum("kn,dkni->di", m, rt.d_link_com[:, legs])
    # chassis and payload: one rigid body of their combined mass and first moment
    body_mass = robot.base_mass_kg + robot.payload_kg
    body_moment = fr.base_rot @ (robot.base_mass_kg * robot.base_com_m
                                 + robot.payload_kg * robot.payload_com_base_m)
    body = body_mass * v + cross3(omega, body_moment)
    return (body + leg) / robot.total_mass_kg
