"""Branch-following closed-form leg IK and its exact derivative (for the sway optimiser).

In: a :class:`~pipeline.robot.model.Robot` with ATHLETE-type legs, a base pose (7,), contact
targets (K, 3) in {W} for K leg instances (``leg_index`` (K,) 0-based) and the reference joint
angles (K, 6) whose IK branch is to be followed. Out: joint angles (K, 6) rad, the knee reach
measure c2 (K,) (law of cosines; the target is reachable iff -1 <= c2 <= 1) and, by implicit
differentiation, the joint rates (D, K, 6) along D body twists with every target fixed in {W}.

The closed form and the foot-link policy are those of :func:`pipeline.robot.ik.leg_ik` (foot link
vertical; ankle roll kept at its reference). Unlike ``leg_ik`` the branch (hip yaw pointing at or
away from the ankle, knee sign, ankle flip) is fixed to the reference solution's and angles are
not clipped, so joint-limit and reach constraints stay continuous functions of the body pose.

Implicit derivative: the IK conditions are F(q, pose) = [o_ankle - a*, (u_foot)_x, (u_foot)_y,
q_AR - q_AR,ref] = 0 with a* the ankle target (fixed in {W}) and u_foot the foot-link direction.
Then dF/dq qdot = -dF/dpose (v, omega): rows 0-2 use a_k x (o_ankle - o_k), rows 3-4
(a_k x u_foot)_xy, row 5 selects AR; the right-hand side is the body-point velocity of o_ankle and
(omega x u_foot)_xy (the thesis' leg Jacobian relation J dq = -d contact / d offset, §4.4).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.robot.ik import leg_geometry, rot_y, rot_z
from pipeline.robot.kinematics import cross3
from pipeline.robot.kinematics_rates import LegFrames
from pipeline.robot.model import Robot

TWO_PI = 2.0 * np.pi


def _wrap_near(angle: np.ndarray, ref: np.ndarray) -> np.ndarray:
    return angle + TWO_PI * np.round((ref - angle) / TWO_PI)


@dataclass(frozen=True)
class Branch:
    """IK branch of K instances: hip yaw flipped (K,) bool, knee sign (K,), ankle flip (K,)."""

    psi_flip: np.ndarray
    knee_sign: np.ndarray
    ankle_flip: np.ndarray


_GEOMETRY_CACHE: weakref.WeakKeyDictionary[Robot, np.ndarray] = weakref.WeakKeyDictionary()


def leg_geometry_table(robot: Robot) -> np.ndarray:
    """(L, 5) hp_x, hp_z, thigh, shank, foot lengths (m) of every leg, validated once per robot
    by :func:`pipeline.robot.ik.leg_geometry` and cached for as long as the (immutable) robot
    lives (a weak reference, so a new robot at a reused address never sees a stale entry)."""
    table = _GEOMETRY_CACHE.get(robot)
    if table is None:
        rows = []
        for li in range(robot.n_legs):
            g = leg_geometry(robot, li)
            rows.append([g["hp_x"], g["hp_z"], g["thigh"], g["shank"], g["foot"]])
        table = np.array(rows)
        _GEOMETRY_CACHE[robot] = table
    return table


def _closed_form(robot: Robot, base_pose: np.ndarray, targets: np.ndarray, leg_index: np.ndarray,
                 q_ref: np.ndarray, psi_flip: np.ndarray, knee_sign: np.ndarray,
                 ankle_flip: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    geo = leg_geometry_table(robot)[leg_index]
    hp_x, hp_z, l1, l2, foot = geo.T
    r_b = Rotation.from_quat(base_pose[3:]).as_matrix()
    ankle_w = np.array(targets, dtype=float)
    ankle_w[:, 2] += robot.wheel_radius_m + foot
    r_hip = robot.placement_rot[leg_index, 0]
    rel_b = (ankle_w - base_pose[:3]) @ r_b  # rows: R_b^T (a - p)
    ankle_l = np.einsum("kji,kj->ki", r_hip, rel_b - robot.placement_pos_m[leg_index, 0])
    psi = np.arctan2(ankle_l[:, 1], ankle_l[:, 0]) + np.where(psi_flip, np.pi, 0.0)
    psi = _wrap_near(psi, q_ref[:, 0])
    radial = np.cos(psi) * ankle_l[:, 0] + np.sin(psi) * ankle_l[:, 1]
    u = radial - hp_x
    w = ankle_l[:, 2] - hp_z
    c2 = (u * u + w * w - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    phi2 = knee_sign * np.arccos(np.clip(c2, -1.0, 1.0))
    phi1 = np.arctan2(w, u) - np.arctan2(l2 * np.sin(phi2), l1 + l2 * np.cos(phi2))
    th1, th2 = -phi1, -phi2
    r_k = (r_b[None] @ r_hip) @ rot_z(psi) @ rot_y(th1 + th2)
    d = -r_k[:, 2, :]  # R_k^T (0, 0, -1)
    s_ap = np.hypot(d[:, 1], d[:, 2])
    # ankle flip: the one nearest the reference, so KR/AP stay continuous through AP = 0
    # (the wrist singularity, where a fixed flip would jump KR by pi)
    best = None
    for fl in (ankle_flip, -ankle_flip):
        kr = np.where(s_ap < 1e-9, q_ref[:, 3], np.arctan2(fl * d[:, 1], -fl * d[:, 2]))
        ap = np.arctan2(fl * s_ap, d[:, 0])
        cand = np.stack([psi, th1, th2, kr, ap, q_ref[:, 5]], axis=1)
        cand[:, 1:5] = _wrap_near(cand[:, 1:5], q_ref[:, 1:5])
        dist = np.linalg.norm(cand[:, 3:5] - q_ref[:, 3:5], axis=1)
        if best is None:
            best, best_d = cand, dist
        else:
            take = dist < best_d
            best = np.where(take[:, None], cand, best)
    assert best is not None
    return best, c2


def find_branch(robot: Robot, base_pose: np.ndarray, targets: np.ndarray, leg_index: np.ndarray,
                q_ref: np.ndarray) -> Branch:
    """The branch (of 8) whose solution is nearest ``q_ref`` (K, 6) at ``base_pose``."""
    k_count = len(leg_index)
    best = np.full(k_count, np.inf)
    out = [np.zeros(k_count, bool), np.ones(k_count), np.ones(k_count)]
    for pf in (False, True):
        for ks in (1.0, -1.0):
            for af in (1.0, -1.0):
                q, _ = _closed_form(robot, base_pose, targets, leg_index, q_ref,
                                    np.full(k_count, pf), np.full(k_count, ks),
                                    np.full(k_count, af))
                dist = np.linalg.norm(q - q_ref, axis=1)
                better = dist < best
                best = np.where(better, dist, best)
                out[0] = np.where(better, pf, out[0])
                out[1] = np.where(better, ks, out[1])
                out[2] = np.where(better, af, out[2])
    return Branch(psi_flip=out[0].astype(bool), knee_sign=out[1], ankle_flip=out[2])


def branch_ik(robot: Robot, base_pose: np.ndarray, targets: np.ndarray, leg_index: np.ndarray,
              q_ref: np.ndarray, branch: Branch) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (K, 6) rad (unclipped) and reach measure c2 (K,) on a fixed branch."""
    return _closed_form(robot, base_pose, targets, leg_index, q_ref, branch.psi_flip,
                        branch.knee_sign, branch.ankle_flip)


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
    rhs[:, :, 0:3] = v[:, None, :] + cross3(omega[:, None, :], ankle[None] - fr.base_pos)
    rhs[:, :, 3:5] = cross3(omega[:, None, :], u_f[None])[..., :2]
    try:
        return np.linalg.solve(mat[None], -rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        # a stretched knee (an unreachable trial target, clipped): least-squares rates; the
        # reach constraint, not these rates, then steers the optimiser back
        pinv = np.linalg.pinv(mat, rcond=1e-10)
        return -np.einsum("kij,dkj->dki", pinv, rhs)


def ankle_targets(robot: Robot, targets: np.ndarray, leg_index: np.ndarray) -> np.ndarray:
    """(K, 3) ankle positions the foot-link policy puts above contact targets (K, 3)."""
    up = robot.wheel_radius_m + robot.foot_pos_m[leg_index, 0]
    out = np.array(targets, dtype=float)
    out[:, 2] += up
    return out


def reach_rates(robot: Robot, fr: LegFrames, d_origins: np.ndarray,
                ankle_target: np.ndarray) -> np.ndarray:
    """(D, K) rate of c2 with the ankle target fixed in {W}: d|a* - o_HP|^2 / (2 l1 l2)."""
    l1 = robot.placement_pos_m[fr.leg_index, 2, 0]
    l2 = robot.placement_pos_m[fr.leg_index, 4, 0]
    rel = ankle_target - fr.origins[:, 1]
    d_origins_hp = d_origins[:, :, 1]
    return -2.0 * np.einsum("ki,dki->dk", rel, d_origins_hp) / (2.0 * l1 * l2)
