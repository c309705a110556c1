"""The closed form of the ATHLETE leg's inverse kinematics, batched over leg instances.

In: a :class:`~pipeline.robot.model.Robot` whose legs have ATHLETE's topology (checked by
:func:`leg_geometry`), base poses (K, 7), contact targets (K, 3) {W} m, the 0-based legs (K,)
and reference joint angles (K, 6) rad. Out: joint angles (K, 6) rad on the branch within
limits nearest the reference (:func:`closed_form_ik`), and the kernels the fixed-branch IK of
the sway optimiser shares (:func:`knee_angles`, :func:`wrist_angles`). The closed form itself
(foot-link policy, branches, law of cosines) is described in :mod:`pipeline.robot.ik`, the
entry points' module.
"""

from __future__ import annotations

import weakref

import numpy as np

from pipeline.errors import RobotModelError
from pipeline.robot.model import Robot
from pipeline.robot.rotations import base_rotation

_EXPECTED_AXES = np.array(
    [[0, 0, 1], [0, 1, 0], [0, 1, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0]], dtype=float
)
_LIMIT_TOL = 1e-9
_DOWN_W = np.array([0.0, 0.0, -1.0])


def leg_geometry(robot: Robot, leg_index: int) -> dict[str, float]:
    """Link lengths (m) of 0-based leg ``leg_index`` of an ATHLETE-type leg, checked against
    the expected topology: hp_x, hp_z (hip-yaw to hip-pitch offsets), thigh, shank, foot.
    Raises RobotModelError for another topology."""
    if robot.joints_per_leg != 6 or not np.allclose(robot.axis[leg_index], _EXPECTED_AXES):
        raise RobotModelError(
            f"{robot.name} leg {robot.leg_names[leg_index]} is not an ATHLETE-type leg "
            "(HY z, HP y, KP y, KR x, AP y, AR x); closed-form IK does not apply"
        )
    pos = robot.placement_pos_m[leg_index]
    rot = robot.placement_rot[leg_index]
    if not np.allclose(rot[1:], np.eye(3)):
        raise RobotModelError(f"{robot.name}: joints after hip yaw must be unrotated for IK")
    if not (np.allclose(pos[2, 1:], 0) and np.allclose(pos[3], 0) and np.allclose(pos[4, 1:], 0)
            and np.allclose(pos[5], 0) and np.allclose(pos[1, 1], 0)
            and np.allclose(robot.foot_pos_m[leg_index, 1:], 0)):
        raise RobotModelError(
            f"{robot.name} leg {robot.leg_names[leg_index]}: link offsets must lie along the "
            "link x axes (roll joints coincident with the pitch joint before them)"
        )
    return {"hp_x": float(pos[1, 0]), "hp_z": float(pos[1, 2]), "thigh": float(pos[2, 0]),
            "shank": float(pos[4, 0]), "foot": float(robot.foot_pos_m[leg_index, 0])}


def rot_y(theta: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations about y by ``theta`` (...) rad."""
    c, s = np.cos(theta), np.sin(theta)
    z, o = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1),
                     np.stack([-s, z, c], -1)], -2)


def rot_z(theta: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations about z by ``theta`` (...) rad."""
    c, s = np.cos(theta), np.sin(theta)
    z, o = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1),
                     np.stack([z, z, o], -1)], -2)


_GEOMETRY_CACHE: weakref.WeakKeyDictionary[Robot, np.ndarray] = weakref.WeakKeyDictionary()


def leg_geometry_table(robot: Robot) -> np.ndarray:
    """(L, 5) hp_x, hp_z, thigh, shank, foot lengths (m) of every leg, validated once per robot
    by :func:`leg_geometry` and cached for as long as the (immutable) robot lives (a weak
    reference, so a new robot at a reused address never sees a stale entry)."""
    table = _GEOMETRY_CACHE.get(robot)
    if table is None:
        rows = []
        for li in range(robot.n_legs):
            g = leg_geometry(robot, li)
            rows.append([g["hp_x"], g["hp_z"], g["thigh"], g["shank"], g["foot"]])
        table = np.array(rows)
        _GEOMETRY_CACHE[robot] = table
    return table


def ankle_targets(robot: Robot, targets: np.ndarray, leg_index: np.ndarray) -> np.ndarray:
    """(K, 3) ankle positions in {W} the foot-link policy puts above contact targets (K, 3)
    of the 0-based legs ``leg_index`` (K,): raised by the wheel radius and the foot link."""
    up = robot.wheel_radius_m + robot.foot_pos_m[leg_index, 0]
    out = np.array(targets, dtype=float)
    out[:, 2] += up
    return out


def ankle_in_hip_frame(robot: Robot, leg_index: np.ndarray, ankle_base_m: np.ndarray
                       ) -> np.ndarray:
    """(K, 3) ankle targets in each leg's hip-yaw frame {L}: R_hip^T (b - p_hip), for the
    ankles b = R_b^T (a - p) (K, 3) m in {R}."""
    return np.einsum("kji,kj->ki", robot.placement_rot[leg_index, 0],
                     ankle_base_m - robot.placement_pos_m[leg_index, 0])


def knee_angles(ankle_l: np.ndarray, psi: np.ndarray, geo: np.ndarray, knee_sign: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hip pitch, knee pitch (K,) rad and the reach measure c2 (K,) for hip yaws ``psi`` (K,),
    ankles in {L} (K, 3), leg geometry rows (K, 5) of :func:`leg_geometry_table` and knee
    signs (K,) +-1 (module docstring)."""
    hp_x, hp_z, l1, l2 = geo[:, 0], geo[:, 1], geo[:, 2], geo[:, 3]
    radial = np.cos(psi) * ankle_l[:, 0] + np.sin(psi) * ankle_l[:, 1]
    u = radial - hp_x
    w = ankle_l[:, 2] - hp_z
    c2 = (u * u + w * w - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    phi2 = knee_sign * np.arccos(np.clip(c2, -1.0, 1.0))
    phi1 = np.arctan2(w, u) - np.arctan2(l2 * np.sin(phi2), l1 + l2 * np.cos(phi2))
    return -phi1, -phi2, c2


def wrist_angles(r_base_hip: np.ndarray, psi: np.ndarray, pitch_sum: np.ndarray,
                 flip: np.ndarray | float, kr_ref: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Knee roll and ankle pitch (K,) rad that point the foot link down: ``r_base_hip``
    (K, 3, 3) = R_b R_hip, hip yaw ``psi`` and hip + knee pitch ``pitch_sum`` (K,) rad, the
    ankle flip +-1; where the shank is vertical (the wrist singularity) the knee roll is
    ``kr_ref`` (K,)."""
    r_k = r_base_hip @ rot_z(psi) @ rot_y(pitch_sum)
    d = np.einsum("kji,j->ki", r_k, _DOWN_W)  # R_k^T (0, 0, -1): world down in the shank frame
    s_ap = np.hypot(d[:, 1], d[:, 2])
    kr = np.where(s_ap < 1e-9, kr_ref, np.arctan2(flip * d[:, 1], -flip * d[:, 2]))
    return kr, np.arctan2(flip * s_ap, d[:, 0])


def _within_limits(q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``q`` (N, 6) with the pitch and roll angles moved by 2 pi where that brings them inside
    [lo, hi] ((6,) or (N, 6)) (in place); returns the (N,) rows then entirely within limits."""
    for j in (1, 2, 3, 4):
        lo_j, hi_j = lo[..., j] - _LIMIT_TOL, hi[..., j] + _LIMIT_TOL
        for shift in (-2 * np.pi, 2 * np.pi):
            alt = q[:, j] + shift
            move = ((q[:, j] < lo_j) | (q[:, j] > hi_j)) & (alt >= lo_j) & (alt <= hi_j)
            q[:, j] = np.where(move, alt, q[:, j])
    return np.all((q >= lo - _LIMIT_TOL) & (q <= hi + _LIMIT_TOL), axis=1)


_BRANCHES = np.array([(pb, wrap, sign, flip) for pb in (0.0, np.pi)
                      for wrap in (-2 * np.pi, 0.0, 2 * np.pi) for sign in (1.0, -1.0)
                      for flip in (1.0, -1.0)])
"""(24, 4) the closed form's branches: hip yaw psi0 + (0 | pi), wrapped by -2pi, 0, 2pi;
knee sign; ankle flip (module docstring), in the order ties are broken."""
_CHUNK_ROWS = 2048
"""Leg instances per batch of :func:`closed_form_ik` (24 branches each: bounded memory)."""


def closed_form_ik(robot: Robot, leg_index: np.ndarray, pose: np.ndarray, target: np.ndarray,
                   q_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The closed form for K leg instances at once: 0-based legs ``leg_index`` (K,), checked
    base poses (K, 7), finite contact targets (K, 3) {W} m, reference angles (K, 6) rad.
    Every branch (:data:`_BRANCHES`) of every instance is evaluated in one batch (chunks of
    :data:`_CHUNK_ROWS` instances). Returns the angles (K, 6) rad of the branch within limits
    nearest the reference, clipped to them; ok (K,): some branch reaches within limits (where
    False the angles are meaningless); the ankles in {L} (K, 3) (for the message)."""
    k_all = len(leg_index)
    n_b = len(_BRANCHES)
    lo_all = robot.q_min_rad.reshape(robot.n_legs, -1)[leg_index]
    hi_all = robot.q_max_rad.reshape(robot.n_legs, -1)[leg_index]
    q_out, ok_out, ankle_out = np.zeros((k_all, 6)), np.zeros(k_all, bool), np.zeros((k_all, 3))
    for a in range(0, k_all, _CHUNK_ROWS):
        sl = slice(a, min(a + _CHUNK_ROWS, k_all))
        legs, p, ref, lo, hi = leg_index[sl], pose[sl], q_ref[sl], lo_all[sl], hi_all[sl]
        k = len(legs)
        geo = leg_geometry_table(robot)[legs]
        r_b = base_rotation(p)
        ankle_b = np.einsum("nji,nj->ni", r_b, ankle_targets(robot, target[sl], legs) - p[:, :3])
        ankle_l = ankle_in_hip_frame(robot, legs, ankle_b)
        r_bh = r_b @ robot.placement_rot[legs, 0]
        psi_base = np.arctan2(ankle_l[:, 1], ankle_l[:, 0])[:, None] + _BRANCHES[None, :, 0]
        psi = (np.arctan2(np.sin(psi_base), np.cos(psi_base)) + _BRANCHES[None, :, 1]).ravel()
        th1, th2, c2 = knee_angles(np.repeat(ankle_l, n_b, 0), psi, np.repeat(geo, n_b, 0),
                                   np.tile(_BRANCHES[:, 2], k))
        kr, ap = wrist_angles(np.repeat(r_bh, n_b, 0), psi, th1 + th2,
                              np.tile(_BRANCHES[:, 3], k), np.repeat(ref[:, 3], n_b))
        q = np.stack([psi, th1, th2, kr, ap, np.repeat(ref[:, 5], n_b)], axis=1)
        valid = ((np.abs(c2) <= 1.0 + 1e-12)
                 & _within_limits(q, np.repeat(lo, n_b, 0), np.repeat(hi, n_b, 0)))
        cand, valid = q.reshape(k, n_b, 6), valid.reshape(k, n_b)
        dist = np.where(valid, np.linalg.norm(cand - ref[:, None, :], axis=2), np.inf)
        q_out[sl] = np.clip(cand[np.arange(k), np.argmin(dist, axis=1)], lo, hi)
        ok_out[sl] = valid.any(axis=1)
        ankle_out[sl] = ankle_l
    return q_out, ok_out, ankle_out
