"""The chain walk of :mod:`pipeline.robot.kinematics` for one base pose (the sway optimiser's
hot path: one pose at a time, where numpy's per-call overhead, not arithmetic, is the cost).

In: a :class:`ChainPlan` of K leg instances (the robot's constant link data gathered once per
robot and ``leg_index`` (K,) 0-based, :func:`chain_plan`), one base rotation (3, 3) {R} -> {W}
and position (3,) m, joint angles (K, n) rad. Out (:func:`walk_one`): joint origins, joint
axes, link centres of mass (K, n, 3) and foot-frame origins (K, 3), all in {W}, m: the same
quantities, by the same maths, as the batched kernel's chain walk at one sample (tested equal
to it in ``tests/robot/test_kinematics_one.py``).

Same maths, fewer calls: each joint rotation is Rodrigues' formula
R_k(q) = a a^T + sin q [a]x + cos q (I - a a^T) with the three constant generators built once
(for a principal axis +-e_k they are 0/+-1 matrices, so the entries are exactly c, +-s, 1, 0 as
in the batched kernel's column mixing); the walk multiplies the K (3, 3) link frames once per
joint (F_k = F_{k-1} Rpl_k R_k(q_k)) and everything else, offsets, axes, link centres of mass,
is one batched product over all joints after the walk.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from pipeline.robot.model import Robot


@dataclass(frozen=True)
class ChainPlan:
    """Constant link data of K leg instances, n joints each (frames of the robot file).

    placement_pos (K, n, 3) m joint origins in the parent link; placement_rot: per joint the
    placement rotations (K, 3, 3), or None where every instance's is the identity;
    axis (K, n, 3) unit joint axes in their own frame; gen_one, gen_sin, gen_cos (K, n, 3, 3)
    the Rodrigues generators a a^T, [a]x, I - a a^T; link_com (K, n, 3) m link centres of
    mass in their link frame; foot_pos (K, 3) m the foot frame in the last link.
    """

    placement_pos: np.ndarray
    placement_rot: tuple[np.ndarray | None, ...]
    axis: np.ndarray
    gen_one: np.ndarray
    gen_sin: np.ndarray
    gen_cos: np.ndarray
    link_com: np.ndarray
    foot_pos: np.ndarray


_PLANS: weakref.WeakKeyDictionary[Robot, dict[tuple[int, ...], ChainPlan]] = (
    weakref.WeakKeyDictionary())


def chain_plan(robot: Robot, leg_index: np.ndarray) -> ChainPlan:
    """The :class:`ChainPlan` of the 0-based legs ``leg_index`` (K,), built once per (immutable)
    robot and index tuple (held by a weak reference to the robot)."""
    key = tuple(int(i) for i in leg_index)
    plans = _PLANS.setdefault(robot, {})
    plan = plans.get(key)
    if plan is None:
        li = np.array(key, dtype=int)
        a = robot.axis[li].astype(float)  # (K, n, 3)
        x, y, z = a[..., 0], a[..., 1], a[..., 2]
        zero = np.zeros_like(x)
        skew = np.stack([np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1),
                         np.stack([-y, x, zero], -1)], -2)
        outer = a[..., :, None] * a[..., None, :]
        eye = np.eye(3)
        rots = []
        for k in range(robot.joints_per_leg):
            rpl = np.array(robot.placement_rot[li, k], dtype=float)
            rots.append(None if np.array_equal(rpl, np.broadcast_to(eye, rpl.shape)) else rpl)
        plan = ChainPlan(placement_pos=np.array(robot.placement_pos_m[li], dtype=float),
                         placement_rot=tuple(rots), axis=a, gen_one=outer, gen_sin=skew,
                         gen_cos=eye - outer, link_com=np.array(robot.link_com_m[li], dtype=float),
                         foot_pos=np.array(robot.foot_pos_m[li], dtype=float))
        plans[key] = plan
    return plan


def quat_matrix(quat: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix of the quaternion x y z w (4,) (normalised here), written out."""
    x, y, z, w = (float(v) for v in quat)
    norm = (x * x + y * y + z * z + w * w) ** 0.5
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    xx, yy, zz, ww = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return np.array([[xx - yy - zz + ww, 2 * (xy - zw), 2 * (xz + yw)],
                     [2 * (xy + zw), -xx + yy - zz + ww, 2 * (yz - xw)],
                     [2 * (xz - yw), 2 * (yz + xw), -xx - yy + zz + ww]])


def walk_one(plan: ChainPlan, r_base: np.ndarray, p_base: np.ndarray, q_leg: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Joint origins, joint axes, link CoMs (K, n, 3) and foot origins (K, 3), {W} m, of the
    plan's K instances at base rotation ``r_base`` (3, 3), position ``p_base`` (3,) m and
    joint angles ``q_leg`` (K, n) rad (module docstring)."""
    k_count, n = q_leg.shape
    s = np.sin(q_leg)[..., None, None]
    c = np.cos(q_leg)[..., None, None]
    joint_rot = plan.gen_one + s * plan.gen_sin + c * plan.gen_cos  # (K, n, 3, 3)
    parent = np.empty((k_count, n + 1, 3, 3))  # frame of link k-1 (k = 0: the base), then last
    axis_frame = np.empty((k_count, n, 3, 3))  # parent frame times the placement rotation
    frame = np.broadcast_to(r_base, (k_count, 3, 3))
    for k in range(n):
        parent[:, k] = frame
        rpl = plan.placement_rot[k]
        if rpl is not None:
            frame = frame @ rpl
        axis_frame[:, k] = frame
        frame = frame @ joint_rot[:, k]
    parent[:, n] = frame
    steps = np.empty((k_count, n + 1, 3))
    steps[:, 0] = p_base
    steps[:, 1:] = (parent[:, :n] @ plan.placement_pos[..., None])[..., 0]
    origins = np.cumsum(steps, axis=1)[:, 1:]
    axes = (axis_frame @ plan.axis[..., None])[..., 0]
    coms = origins + (parent[:, 1:] @ plan.link_com[..., None])[..., 0]
    foot = origins[:, -1] + (frame @ plan.foot_pos[..., None])[..., 0]
    return origins, axes, coms, foot
