"""Forces, sag and joint torques of every sample at the estimated pose (thesis ch. 2, 2.3).

In: a :class:`~pipeline.robot.model.Robot` (with its payload), the pre-sag base poses
(N, 7) in {W}, joint angles (N, J) rad, the lift height of every foot before sag (N, L) m
(eq. 2.10's Delta h: 0 planted, the measured clearance otherwise), the springs and the rows
to solve (N,) bool. Out: :class:`StaticsPass`, all in {W}, N and N m.

Per chunk of samples: contact points and centre of mass at the pre-sag pose -> the
spring-mass solution (:func:`~pipeline.statics.compliant.solve_compliant`, forces and sag
together, partial loads from the lift heights) -> the sagged pose (``apply_sag``) ->
contact Jacobians and gravity torques there -> tau = tau_grav - J^T F (eq. 2.19, the motor
torque holding the pose) -> ratios |tau / tau_max| and the critical joint over loaded legs.
The zero-interaction forces (eq. 2.28-2.29, pseudo-inverse) on the same loaded feet are
computed beside them. Rows where the spring model has no statically stable solution (the
robot would tip) come back with ``converged`` False and NaN forces and torques.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.errors import StaticsError
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.statics.compliant import apply_sag, solve_compliant
from pipeline.statics.pseudoinverse import MIN_LOADED_FEET, zero_interaction_forces
from pipeline.statics.springs import Springs
from pipeline.statics.torques import critical_joint, joint_torques, torque_ratios

CHUNK_ROWS = 8192
"""Samples per chunk (bounds the Jacobians' memory to ~70 MB)."""

ProgressFn = Callable[[int, int], None]


@dataclass(frozen=True)
class StaticsPass:
    """N samples. forces (N, L, 3) spring-mass; forces_pinv (N, L, 3); in_contact (N, L);
    base_pose (N, 7) after sag; contact_presag_m (N, L, 3) tire bottoms before sag;
    tau (N, J); tau_ratio (N, J); max_ratio (N,); critical (N,) int (-1 unsolved);
    converged (N,) bool; tipping (N,) bool: the CoM outside the support polygon."""

    forces: np.ndarray
    forces_pinv: np.ndarray
    in_contact: np.ndarray
    base_pose: np.ndarray
    contact_presag_m: np.ndarray
    tau: np.ndarray
    tau_ratio: np.ndarray
    max_ratio: np.ndarray
    critical: np.ndarray
    converged: np.ndarray
    tipping: np.ndarray


def com_inside_support(contact_xy_m: np.ndarray, com_xy_m: np.ndarray, feet: np.ndarray
                       ) -> np.ndarray:
    """(N,) bool: the centre of mass (N, 2) projects inside the convex hull of the ``feet``
    (N, L) bool contact points (N, L, 2) in {W} (thesis ch. 3's static stability). Outside
    iff some line through the CoM has every foot on one side, i.e. the largest angular gap
    between the feet seen from the CoM exceeds pi."""
    d = contact_xy_m - com_xy_m[:, None, :]
    ang = np.where(feet, np.arctan2(d[..., 1], d[..., 0]), np.inf)
    ang = np.sort(ang, axis=1)
    count = feet.sum(axis=1)
    first = ang[:, 0]
    last = np.take_along_axis(ang, np.maximum(count - 1, 0)[:, None], axis=1)[:, 0]
    gaps = np.diff(np.where(np.isfinite(ang), ang, np.nan), axis=1)
    widest = np.fmax(np.nanmax(np.where(np.isnan(gaps), -np.inf, gaps), axis=1),
                     2 * np.pi - (last - first))
    return np.asarray((count >= MIN_LOADED_FEET) & (widest < np.pi))


def pinv_forces(contact_w: np.ndarray, com_w: np.ndarray, weight_n: float,
                loaded: np.ndarray) -> np.ndarray:
    """Zero-interaction forces (M, L, 3) of :func:`zero_interaction_forces`; rows whose
    loaded feet do not span a support (collinear) come back NaN instead of failing the
    others (the batch is halved until the bad rows are isolated)."""
    if len(contact_w) == 0:
        return np.zeros((0, *contact_w.shape[1:]))
    try:
        return zero_interaction_forces(contact_w, com_w, weight_n, loaded)
    except StaticsError:
        if len(contact_w) == 1:
            return np.full(contact_w.shape, np.nan)
        h = len(contact_w) // 2
        return np.concatenate([pinv_forces(contact_w[:h], com_w[:h], weight_n, loaded[:h]),
                               pinv_forces(contact_w[h:], com_w[h:], weight_n, loaded[h:])])


def to_world(pose: np.ndarray, points_body_m: np.ndarray) -> np.ndarray:
    """Points (M, K, 3) in {R} -> {W} under base poses (M, 7)."""
    rot = Rotation.from_quat(pose[:, 3:]).as_matrix()
    p = points_body_m
    return (rot[:, None, :, 0] * p[..., 0:1] + rot[:, None, :, 1] * p[..., 1:2]
            + rot[:, None, :, 2] * p[..., 2:3] + pose[:, None, :3])


def solve_statics(robot: Robot, pose_presag: np.ndarray, q_rad: np.ndarray, lift_m: np.ndarray,
                  springs: Springs, rows: np.ndarray, support: np.ndarray,
                  centres_body_m: np.ndarray, com_body_m: np.ndarray,
                  progress: ProgressFn | None = None) -> StaticsPass:
    """Spring-mass statics of the ``rows`` samples (module docstring). Rows whose centre of
    mass lies outside the polygon of the ``support`` (N, L) feet would tip: not solved.
    ``centres_body_m`` (N, L, 3) wheel centres and ``com_body_m`` (N, 3) centre of mass in
    {R} (the kinematics at the identity pose) give the pre-sag contacts without a second
    forward-kinematics pass."""
    n, n_legs, n_j = len(q_rad), robot.n_legs, robot.n_joints
    forces = np.full((n, n_legs, 3), np.nan)
    pinv = np.full((n, n_legs, 3), np.nan)
    contact = np.zeros((n, n_legs), dtype=bool)
    pose_out = np.array(pose_presag, dtype=float)
    presag = np.full((n, n_legs, 3), np.nan)
    tau = np.full((n, n_j), np.nan)
    converged = np.zeros(n, dtype=bool)
    tipping = np.zeros(n, dtype=bool)
    idx_all = np.flatnonzero(rows)
    for start in range(0, idx_all.size, CHUNK_ROWS):
        idx = idx_all[start:start + CHUNK_ROWS]
        contact_w = to_world(pose_presag[idx], centres_body_m[idx])
        contact_w[..., 2] -= robot.wheel_radius_m
        com_w = to_world(pose_presag[idx], com_body_m[idx, None, :])[:, 0]
        presag[idx] = contact_w
        stable = com_inside_support(contact_w[..., :2], com_w[:, :2], support[idx])
        tipping[idx] = ~stable
        idx, contact_w, com_w = idx[stable], contact_w[stable], com_w[stable]
        if idx.size == 0:
            if progress is not None:
                progress(min(start + CHUNK_ROWS, idx_all.size), idx_all.size)
            continue
        sol = solve_compliant(contact_w, com_w, robot.weight_n, springs, lift_m[idx],
                              on_failure="flag")
        ok = sol.converged
        good = idx[ok]
        sagged = apply_sag(pose_presag[good], com_w[ok], sol.sag_translation_m[ok],
                           sol.sag_rotvec_rad[ok])
        pose_out[good] = sagged
        kin_s = leg_kinematics(robot, sagged, q_rad[good])
        assert kin_s.jacobian is not None and kin_s.gravity_torque_nm is not None
        f = sol.forces_world_n[ok]
        forces[good] = f
        contact[good] = sol.in_contact[ok]
        tau[good] = joint_torques(kin_s.gravity_torque_nm, kin_s.jacobian, f)
        enough = sol.in_contact[ok].sum(axis=1) >= MIN_LOADED_FEET
        sub = np.flatnonzero(enough)
        pinv[good[sub]] = pinv_forces(contact_w[ok][sub], com_w[ok][sub], robot.weight_n,
                                      sol.in_contact[ok][sub])
        converged[good] = True
        if progress is not None:
            progress(min(start + CHUNK_ROWS, idx_all.size), idx_all.size)
    ratio = torque_ratios(tau, robot.tau_max_nm)
    crit = critical_joint(np.where(np.isfinite(ratio), ratio, -np.inf), contact,
                          robot.joints_per_leg)
    max_ratio = np.where(converged, crit.max_ratio, np.nan)
    critical = np.where(converged, crit.joint_index, -1)
    return StaticsPass(forces=forces, forces_pinv=pinv, in_contact=contact, base_pose=pose_out,
                       contact_presag_m=presag, tau=tau, tau_ratio=ratio, max_ratio=max_ratio,
                       critical=critical, converged=converged, tipping=tipping)


def replace_rows(st: StaticsPass, rows: np.ndarray, new: StaticsPass) -> None:
    """Overwrite the samples ``rows`` (M,) int of ``st`` with the M samples of ``new``."""
    for name in ("forces", "forces_pinv", "in_contact", "base_pose", "contact_presag_m", "tau",
                 "tau_ratio", "max_ratio", "critical", "converged", "tipping"):
        getattr(st, name)[rows] = getattr(new, name)
