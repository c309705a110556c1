"""Closed-form leg inverse kinematics of the ATHLETE leg, batched over samples.

In: a :class:`~pipeline.robot.model.Robot` with ATHLETE-type legs (hip yaw z; hip pitch y;
knee pitch y; knee roll x about the shank; ankle pitch y; ankle roll x about the foot link,
the roll joints coincident with the pitch joint before them), base poses (N, 7), contact-point
targets (N, 3) in {W} (m) and reference joint angles (N, n) or (n,) rad.
Out: joint angles (N, n) rad within limits, on the branch nearest the reference.

Foot-link orientation policy: the foot link (ankle roll -> wheel centre) points straight down
along world -z, so the wheel centre sits one wheel radius above the contact point and the
ankle one foot-link length above the wheel centre. Knee roll and ankle pitch realise that
direction; ankle roll spins the wheel about the (vertical) foot link, moves neither the wheel
centre nor the contact point, and is kept at its reference value (it steers the wheel).
Up to eight branches (hip yaw +-pi, knee up/down, ankle flip), plus hip yaw +-2pi where its
limits allow, are evaluated; the one within limits nearest (Euclidean in rad) the reference
is returned. A target no branch reaches raises :class:`~pipeline.errors.UnreachableError`.
"""

from __future__ import annotations

import numpy as np

from pipeline.errors import RobotModelError, UnreachableError
from pipeline.robot.model import Robot
from pipeline.robot.rotations import base_rotation, check_base_pose

_EXPECTED_AXES = np.array(
    [[0, 0, 1], [0, 1, 0], [0, 1, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0]], dtype=float
)
_LIMIT_TOL = 1e-9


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


def leg_ik(robot: Robot, leg: int, base_pose: np.ndarray, contact_world_m: np.ndarray,
           q_ref_rad: np.ndarray | None = None) -> np.ndarray:
    """Joint angles (N, 6) rad placing 1-based leg ``leg``'s contact point at the targets.

    ``base_pose`` (N, 7) or (7,); ``contact_world_m`` (N, 3) or (3,) in {W}, m;
    ``q_ref_rad`` (N, 6) or (6,) rad, default zeros. Raises UnreachableError naming the leg
    and the first sample that no branch within the joint limits reaches.
    """
    li = leg - 1
    sl = robot.leg_slice(leg)
    geo = leg_geometry(robot, li)
    target = np.atleast_2d(np.asarray(contact_world_m, dtype=float))
    pose = check_base_pose(base_pose)
    n_s = max(len(target), len(pose))
    target = np.broadcast_to(target, (n_s, 3))
    pose = np.broadcast_to(pose, (n_s, 7))
    q_ref = np.zeros(6) if q_ref_rad is None else np.asarray(q_ref_rad, dtype=float)
    q_ref = np.broadcast_to(np.atleast_2d(q_ref), (n_s, 6))
    if not np.all(np.isfinite(target)):
        raise UnreachableError(f"leg {leg}: contact target contains NaN or inf")
    r_b = base_rotation(np.ascontiguousarray(pose))
    ankle_w = target.copy()
    ankle_w[:, 2] += robot.wheel_radius_m + geo["foot"]
    r_hip = robot.placement_rot[li, 0]
    p_hip = robot.placement_pos_m[li, 0]
    ankle_l = np.einsum("ji,nj->ni", r_hip, np.einsum("nji,nj->ni", r_b, ankle_w - pose[:, :3])
                        - p_hip)
    lo, hi = robot.q_min_rad[sl], robot.q_max_rad[sl]
    psi0 = np.arctan2(ankle_l[:, 1], ankle_l[:, 0])
    down_w = np.array([0.0, 0.0, -1.0])
    cands, ok = [], []
    for psi_base in (psi0, psi0 + np.pi):
        for wrap in (-2 * np.pi, 0.0, 2 * np.pi):
            psi = np.arctan2(np.sin(psi_base), np.cos(psi_base)) + wrap
            radial = np.cos(psi) * ankle_l[:, 0] + np.sin(psi) * ankle_l[:, 1]
            u = radial - geo["hp_x"]
            w = ankle_l[:, 2] - geo["hp_z"]
            l1, l2 = geo["thigh"], geo["shank"]
            c2 = (u * u + w * w - l1 * l1 - l2 * l2) / (2 * l1 * l2)
            reach = np.abs(c2) <= 1.0 + 1e-12
            c2 = np.clip(c2, -1.0, 1.0)
            for sign in (1.0, -1.0):
                phi2 = sign * np.arccos(c2)
                phi1 = np.arctan2(w, u) - np.arctan2(l2 * np.sin(phi2), l1 + l2 * np.cos(phi2))
                th1, th2 = -phi1, -phi2
                r_k = (r_b @ r_hip) @ rot_z(psi) @ rot_y(th1 + th2)
                d = np.einsum("nji,j->ni", r_k, down_w)
                s_ap = np.hypot(d[:, 1], d[:, 2])
                degenerate = s_ap < 1e-9
                for flip in (1.0, -1.0):
                    kr = np.where(degenerate, q_ref[:, 3],
                                  np.arctan2(flip * d[:, 1], -flip * d[:, 2]))
                    ap = np.arctan2(flip * s_ap, d[:, 0])
                    q = np.stack([psi, th1, th2, kr, ap, q_ref[:, 5]], axis=1)
                    # map the pitch angles to the representative within limits if one exists
                    for j in (1, 2, 3, 4):
                        for shift in (-2 * np.pi, 2 * np.pi):
                            alt = q[:, j] + shift
                            move = ((q[:, j] < lo[j] - _LIMIT_TOL) | (q[:, j] > hi[j] + _LIMIT_TOL)
                                    ) & (alt >= lo[j] - _LIMIT_TOL) & (alt <= hi[j] + _LIMIT_TOL)
                            q[:, j] = np.where(move, alt, q[:, j])
                    within = np.all((q >= lo - _LIMIT_TOL) & (q <= hi + _LIMIT_TOL), axis=1)
                    cands.append(q)
                    ok.append(reach & within)
    cand = np.stack(cands, axis=1)  # (N, B, 6)
    valid = np.stack(ok, axis=1)  # (N, B)
    dist = np.linalg.norm(cand - q_ref[:, None, :], axis=2)
    dist = np.where(valid, dist, np.inf)
    best = np.argmin(dist, axis=1)
    bad = ~valid.any(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        span = float(np.hypot(*_planar_offset(ankle_l[i], geo)))
        max_reach = geo["thigh"] + geo["shank"]
        why = (f"hip-pitch-to-ankle distance {span:.4f} m exceeds the reach {max_reach:.4f} m"
               if span > max_reach + 1e-9 else "every branch violates a joint limit")
        raise UnreachableError(
            f"leg {leg}: contact target {np.round(target[i], 4).tolist()} m (sample {i}) is "
            f"unreachable: {why}; move the footfall or the body"
        )
    return np.clip(cand[np.arange(n_s), best], lo, hi)


def _planar_offset(ankle_leg_m: np.ndarray, geo: dict[str, float]) -> tuple[float, float]:
    radial = float(np.hypot(ankle_leg_m[0], ankle_leg_m[1]))
    return radial - geo["hp_x"], float(ankle_leg_m[2] - geo["hp_z"])


def solve_ik(robot: Robot, base_pose: np.ndarray, contacts_world_m: np.ndarray,
             q_ref_rad: np.ndarray | None = None, legs: tuple[int, ...] | None = None
             ) -> np.ndarray:
    """Joint angles (N, J) rad for contact targets (N, L, 3) of every leg (or of ``legs``,
    1-based; the other legs keep ``q_ref_rad``). ``q_ref_rad`` (N, J) or (J,), default zeros."""
    contacts = np.asarray(contacts_world_m, dtype=float)
    if contacts.ndim == 2:
        contacts = contacts[None]
    n_s = contacts.shape[0]
    q_ref = np.zeros(robot.n_joints) if q_ref_rad is None else np.asarray(q_ref_rad, float)
    q = np.array(np.broadcast_to(np.atleast_2d(q_ref), (n_s, robot.n_joints)))
    for leg in legs or tuple(range(1, robot.n_legs + 1)):
        sl = robot.leg_slice(leg)
        q[:, sl] = leg_ik(robot, leg, base_pose, contacts[:, leg - 1], q[:, sl])
    return q
