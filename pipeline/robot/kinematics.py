"""Batched forward kinematics, contact Jacobians and gravity torques of every leg.

In: a :class:`~pipeline.robot.model.Robot`, base poses (N, 7) = x y z qx qy qz qw of {R} in {W}
(m, unit quaternion) and joint angles (N, J) rad in the robot's leg-major order.
Out: a :class:`LegKinematics` of (N, L, ...) arrays in {W}. Samples are processed in chunks
of ``chunk`` (2048: cache-sized, measured fastest) so intermediate memory stays bounded
for N = 1,000,000 (:func:`iter_leg_kinematics` streams the chunks).

The kernel walks each leg's chain once per joint index, vectorised over samples *and* legs;
a chunk of one sample (the sway optimiser, the numerical IK: one pose at a time) takes the
one-pose walk of :mod:`pipeline.robot.kinematics_one` instead, the same maths in fewer numpy
calls (the Pinocchio model is the reference;
``tests/robot/test_kinematics_vs_pinocchio.py`` checks every output against Pinocchio's
per-configuration frame placements, frame Jacobians and generalized gravity).
Conventions (docs/conventions.md):

* contact point = foot (wheel-centre) frame origin minus the wheel radius along world z;
* Jacobian column k of leg l = a_k x (p_contact - p_k): the world-frame velocity, per unit
  rate of joint k, of the material point of the (locked) wheel that touches the ground
  (thesis eqs. 2.16-2.18 in {W}). This is the Jacobian for which tau = J^T F holds for a force
  F applied at the contact point; it equals Pinocchio's frame Jacobian of the wheel centre
  shifted to the contact point, J_v - [c - f]x J_w. For vertical forces it is
  interchangeable with the wheel-centre Jacobian, for tangential ones it is not;
* gravity torque tau_grav,k = -a_k . ((c_k - p_k) x M_k g), with M_k, c_k the mass and centre
  of mass of everything distal to joint k (thesis eq. 2.19's tau_grav): the torque the motor
  must apply to hold the leg against gravity (base held), equal to Pinocchio's g(q).
"""

from __future__ import annotations

import weakref
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from pipeline.robot.kinematics_one import chain_plan, quat_matrix, walk_one
from pipeline.robot.model import GRAVITY_WORLD_M_S2, Robot
from pipeline.robot.rotations import (
    base_rotation,
    check_base_pose,
    check_joint_angles,
    rotation_matrices_about,
)

DEFAULT_CHUNK = 2048


@dataclass(frozen=True)
class LegKinematics:
    """Kinematics of N samples; L legs, n joints per leg; all vectors in {W}.

    contact_world_m : (N, L, 3) tire contact points, m.
    foot_world_m : (N, L, 3) foot-frame (wheel-centre) origins, m.
    jacobian : (N, L, 3, n) d contact_world / d q_leg, m/rad (None if not asked for).
    gravity_torque_nm : (N, L, n) tau_grav, N m (None if not asked for).
    com_world_m : (N, 3) whole-robot centre of mass including payload, m.
    joint_origin_world_m : (N, L, n, 3) joint origins, m (only with ``frames=True``).
    joint_axis_world : (N, L, n, 3) unit joint axes (only with ``frames=True``).
    link_com_world_m : (N, L, n, 3) centre of mass of the link each joint moves, m (only with
        ``frames=True``).
    """

    contact_world_m: np.ndarray
    foot_world_m: np.ndarray
    com_world_m: np.ndarray
    jacobian: np.ndarray | None = None
    gravity_torque_nm: np.ndarray | None = None
    joint_origin_world_m: np.ndarray | None = None
    joint_axis_world: np.ndarray | None = None
    link_com_world_m: np.ndarray | None = None


_PRINCIPAL = {0: (1, 2), 1: (2, 0), 2: (0, 1)}
"""For a rotation about principal axis k: the two columns (i, j) of R it mixes, as
R_k(q) = [.. c e_i + s e_j .., .. -s e_i + c e_j ..] in the rotated pair."""


def _principal_axis(axes: np.ndarray) -> tuple[int, np.ndarray | None] | None:
    """The principal axis index k with ``axes`` (..., 3) = sign * e_k for every leg, and the
    signs (...,) (None when all are +1: a joint whose URDF axis is -e_k turns the other way,
    as Pinocchio's unaligned revolute joints of mirrored legs do), or None."""
    for k in range(3):
        others = np.delete(axes, k, axis=-1)
        if np.all(others == 0.0) and np.all(np.abs(axes[..., k]) == 1.0):
            signs = axes[..., k]
            return k, (None if np.all(signs == 1.0) else signs.copy())
    return None


_Layout = tuple[tuple[tuple[int, np.ndarray | None] | None, bool], ...]
_LAYOUT: weakref.WeakKeyDictionary[Robot, _Layout] = weakref.WeakKeyDictionary()


def _joint_layout(robot: Robot) -> _Layout:
    """Per joint index k: the (signed) principal axis of every leg's joint k (or None) and
    whether every leg's placement rotation is the identity; computed once per (immutable)
    robot, held by a weak reference (no stale entry for a new robot at a reused address)."""
    layout = _LAYOUT.get(robot)
    if layout is None:
        eye = np.eye(3)
        layout = tuple((_principal_axis(robot.axis[:, k]),
                        bool(np.array_equal(robot.placement_rot[:, k],
                                            np.broadcast_to(eye, robot.placement_rot[:, k].shape))))
                       for k in range(robot.joints_per_leg))
        _LAYOUT[robot] = layout
    return layout


def _walk_chains(robot: Robot, r_base: np.ndarray, p_base: np.ndarray, q_leg: np.ndarray,
                 li: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Walk every leg instance's chain from the base out (:func:`chunk_kernel`): joint
    origins, joint axes and link CoMs (M, K, n, 3) and the foot frames' origins (M, K, 3), all
    in {W}, m, for base rotations (M, 3, 3), positions (M, 3) and joint angles (M, K, n)."""
    m, n_legs, n = q_leg.shape
    cols = [np.broadcast_to(r_base[:, None, :, k], (m, n_legs, 3)) for k in range(3)]
    pos: np.ndarray = np.broadcast_to(p_base[:, None], (m, n_legs, 3))
    origins = np.empty((m, n_legs, n, 3))
    axes = np.empty((m, n_legs, n, 3))
    coms = np.empty((m, n_legs, n, 3))

    def apply(vec_leg: np.ndarray) -> np.ndarray:
        """R v for per-leg constant vectors v (L, 3) -> (M, L, 3)."""
        return (cols[0] * vec_leg[None, :, 0, None] + cols[1] * vec_leg[None, :, 1, None]
                + cols[2] * vec_leg[None, :, 2, None])

    layout = _joint_layout(robot)
    all_legs = n_legs == robot.n_legs and bool(np.array_equal(li, np.arange(robot.n_legs)))
    for k in range(n):
        pos = pos + apply(robot.placement_pos_m[li, k])
        shared_axis, unrotated = layout[k]
        if not unrotated:
            rpl = robot.placement_rot[li, k]  # (K, 3, 3)
            cols = [apply(rpl[:, :, j]) for j in range(3)]
        origins[:, :, k] = pos
        principal = shared_axis if all_legs else _principal_axis(robot.axis[li, k])
        angle = q_leg[:, :, k, None]
        if principal is not None:
            p_k, signs = principal
            i, j = _PRINCIPAL[p_k]
            c, s_ = np.cos(angle), np.sin(angle)
            if signs is None:
                axes[:, :, k] = cols[p_k]
            else:  # about -e_k: the angle's sine and the world axis change sign
                axes[:, :, k] = cols[p_k] * signs[None, :, None]
                s_ = s_ * signs[None, :, None]
            cols[i], cols[j] = c * cols[i] + s_ * cols[j], c * cols[j] - s_ * cols[i]
        else:
            axes[:, :, k] = apply(robot.axis[li, k])
            rq = rotation_matrices_about(np.broadcast_to(robot.axis[li, k], (m, n_legs, 3)),
                                         q_leg[:, :, k])
            cols = [cols[0] * rq[..., 0, j, None] + cols[1] * rq[..., 1, j, None]
                    + cols[2] * rq[..., 2, j, None] for j in range(3)]
        coms[:, :, k] = pos + apply(robot.link_com_m[li, k])
    return origins, axes, coms, pos + apply(robot.foot_pos_m[li])


def _gravity_torques(masses: np.ndarray, coms: np.ndarray, origins: np.ndarray,
                     axes: np.ndarray) -> np.ndarray:
    """(M, K, n) gravity torques, N m: tau_k = -a_k . (lever_k x g), with lever_k the first
    moment of the subtree distal to joint k about its origin (accumulated from the foot
    inwards); ``masses`` (K, n) kg, the rest (M, K, n, 3) {W}."""
    moments = masses[None, :, :, None] * coms  # (M, L, n, 3)
    sub_moment = np.cumsum(moments[:, :, ::-1], axis=2)[:, :, ::-1]
    sub_mass = np.cumsum(masses[:, ::-1], axis=1)[:, ::-1]  # (K, n)
    lever = sub_moment - sub_mass[None, :, :, None] * origins
    g = GRAVITY_WORLD_M_S2
    lxg = np.stack([lever[..., 1] * g[2] - lever[..., 2] * g[1],
                    lever[..., 2] * g[0] - lever[..., 0] * g[2],
                    lever[..., 0] * g[1] - lever[..., 1] * g[0]], axis=-1)
    return np.asarray(-(axes * lxg).sum(axis=-1))


def chunk_kernel(robot: Robot, pose: np.ndarray, q: np.ndarray, want_jac: bool,
                 want_grav: bool, want_frames: bool, leg_index: np.ndarray | None = None
                 ) -> dict[str, np.ndarray]:
    """Kinematics of one chunk; ``pose`` (M, 7) checked, ``q`` (M, K * n) checked.

    ``leg_index`` (K,) 0-based: which robot leg each of the K *leg instances* is (default
    ``arange(L)``: every leg once; a leg may appear several times, e.g. a stepping leg at its
    lift and drop waypoints); the whole-robot CoM uses the first L instances, which must then
    be the legs in order. The frame of each link is carried as its three world-frame column
    vectors ``cols[k]`` (M, K, 3) (R e_x, R e_y, R e_z), so a joint rotation about a principal
    axis mixes two columns with elementwise operations instead of a 3x3 matrix product.
    Returns arrays keyed contact, foot, com and (if asked) jac, grav, origins, axes, link_com.
    """
    m = len(pose)
    li = np.arange(robot.n_legs) if leg_index is None else np.asarray(leg_index, dtype=int)
    q_leg = q.reshape(m, len(li), robot.joints_per_leg)
    p_base = pose[:, :3]
    if m == 1:  # one pose (the sway optimiser, the numerical IK): the walk of kinematics_one
        r_base = quat_matrix(pose[0, 3:])[None]
        origins, axes, coms, foot = (
            a[None] for a in walk_one(chain_plan(robot, li), r_base[0], p_base[0], q_leg[0]))
    else:
        r_base = base_rotation(pose)  # (M, 3, 3)
        origins, axes, coms, foot = _walk_chains(robot, r_base, p_base, q_leg, li)
    contact = foot.copy()
    contact[..., 2] -= robot.wheel_radius_m

    masses = robot.link_mass_kg[li]  # (K, n)
    first = slice(0, robot.n_legs)
    leg_moment = (masses[None, first, :, None] * coms[:, first]).sum(axis=(1, 2))
    base_com = p_base + r_base @ robot.base_com_m
    payload_com = p_base + r_base @ robot.payload_com_base_m
    com = (robot.base_mass_kg * base_com + robot.payload_kg * payload_com + leg_moment)
    com /= robot.total_mass_kg
    out = {"contact": contact, "foot": foot, "com": com}
    if want_jac:
        out["jac"] = cross3(axes, contact[:, :, None, :] - origins).transpose(0, 1, 3, 2)
    if want_grav:
        out["grav"] = _gravity_torques(masses, coms, origins, axes)
    if want_frames:
        out["origins"] = origins
        out["axes"] = axes
        out["link_com"] = coms
    return out


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (3,), broadcast, elementwise (faster than ``np.cross`` for
    both large stacks and the small arrays of the sway optimiser)."""
    out = np.empty(np.broadcast(a, b).shape)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    np.subtract(a1 * b2, a2 * b1, out=out[..., 0])
    np.subtract(a2 * b0, a0 * b2, out=out[..., 1])
    np.subtract(a0 * b1, a1 * b0, out=out[..., 2])
    return out


def cross_matrices(v: np.ndarray) -> np.ndarray:
    """[v]x (..., 3, 3) of vectors v (..., 3): [v]x @ b == v x b (for one vector crossed
    with many, a matrix product beats :func:`cross3`'s nine elementwise operations)."""
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def iter_leg_kinematics(robot: Robot, base_pose: np.ndarray, q_rad: np.ndarray, *,
                        chunk: int = DEFAULT_CHUNK, jacobians: bool = True,
                        gravity: bool = True, frames: bool = False
                        ) -> Iterator[tuple[slice, LegKinematics]]:
    """Yield ``(rows, LegKinematics)`` chunk by chunk, for streaming over very long logs."""
    pose = check_base_pose(base_pose)
    q = check_joint_angles(q_rad, robot.n_joints, robot.joint_names)
    if len(pose) != len(q):
        pose = np.broadcast_to(pose, (len(q), 7)) if len(pose) == 1 else pose
        if len(pose) != len(q):
            from pipeline.errors import InputValueError

            raise InputValueError(
                f"base_pose has {len(pose)} samples but q has {len(q)}; give one pose per sample"
            )
    for start in range(0, len(q), chunk):
        rows = slice(start, min(start + chunk, len(q)))
        o = chunk_kernel(robot, pose[rows], q[rows], jacobians, gravity, frames)
        yield rows, LegKinematics(
            contact_world_m=o["contact"], foot_world_m=o["foot"], com_world_m=o["com"],
            jacobian=o.get("jac"), gravity_torque_nm=o.get("grav"),
            joint_origin_world_m=o.get("origins"), joint_axis_world=o.get("axes"),
            link_com_world_m=o.get("link_com"),
        )


def leg_kinematics(robot: Robot, base_pose: np.ndarray, q_rad: np.ndarray, *,
                   chunk: int = DEFAULT_CHUNK, jacobians: bool = True, gravity: bool = True,
                   frames: bool = False) -> LegKinematics:
    """Kinematics of all N samples (see :class:`LegKinematics` for the arrays).

    ``base_pose`` may be one (7,) pose shared by every sample. Raises
    :class:`~pipeline.errors.InputValueError` for NaN/inf angles or a zero-norm quaternion.
    """
    parts = list(iter_leg_kinematics(robot, base_pose, q_rad, chunk=chunk, jacobians=jacobians,
                                     gravity=gravity, frames=frames))
    if len(parts) == 1:
        return parts[0][1]

    def cat(attr: str) -> np.ndarray | None:
        first = getattr(parts[0][1], attr)
        if first is None:
            return None
        return np.concatenate([getattr(p, attr) for _, p in parts], axis=0)

    return LegKinematics(
        contact_world_m=cat("contact_world_m"),  # type: ignore[arg-type]
        foot_world_m=cat("foot_world_m"),  # type: ignore[arg-type]
        com_world_m=cat("com_world_m"),  # type: ignore[arg-type]
        jacobian=cat("jacobian"),
        gravity_torque_nm=cat("gravity_torque_nm"),
        joint_origin_world_m=cat("joint_origin_world_m"),
        joint_axis_world=cat("joint_axis_world"),
        link_com_world_m=cat("link_com_world_m"),
    )
