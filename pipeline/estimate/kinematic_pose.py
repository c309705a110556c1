"""The body pose before sag from kinematics alone: support-plane tilt and height + odometry.

In: wheel centres in {R} (N, L, 3) m, the :class:`~pipeline.estimate.support.Support`, the
wheel radius (m) and the initial heading yaw0 (rad). Out: :class:`KinematicPose`: the
pre-sag base poses (N, 7) x y z qx qy qz qw of {R} in {W}, every foot's lift height
(N, L) m for eq. 2.10, and the odometry's world footfalls.

The tilt R_tilt is the smallest rotation taking the ground normal n (in {R}) to world z
(so roll and pitch come from the plane, yaw from the odometry):
R_pre = R_z(yaw) R_tilt, p_pre = (x, y, height). Tire bottoms in the level frame {H}:
u_i = R_tilt c_i - r e_z (:mod:`pipeline.estimate.odometry`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.estimate.odometry import Odometry, leg_odometry
from pipeline.estimate.support import Support


@dataclass(frozen=True)
class KinematicPose:
    """pose_presag (N, 7) in {W}; lift_m (N, L) m (0 for support feet, clearance >= 0 for the
    others); tilt (N,) Rotation {R} -> {H}; odometry: :class:`Odometry`."""

    pose_presag: np.ndarray
    lift_m: np.ndarray
    tilt: Rotation
    odometry: Odometry


def level_rotation(normal_body: np.ndarray) -> Rotation:
    """(N,) smallest rotations taking unit normals (N, 3) in {R} to e_z."""
    n = normal_body / np.linalg.norm(normal_body, axis=1, keepdims=True)
    axis = np.stack([n[:, 1], -n[:, 0], np.zeros(len(n))], axis=1)
    s = np.linalg.norm(axis, axis=1)
    angle = np.arctan2(s, n[:, 2])
    unit = np.where(s[:, None] > 1e-15, axis / np.maximum(s, 1e-300)[:, None], 0.0)
    return Rotation.from_rotvec(unit * angle[:, None])


def kinematic_pose(centres_body_m: np.ndarray, support: Support, wheel_radius_m: float,
                   yaw0_rad: float, xy0_m: np.ndarray | None = None) -> KinematicPose:
    """Pre-sag poses and lift heights (module docstring); ``xy0_m`` (2,) the first x, y."""
    n, _n_legs, _ = centres_body_m.shape
    tilt = level_rotation(support.normal_body)
    level = _rotate_each(tilt, centres_body_m)
    odo = leg_odometry(level[..., :2], support.support, support.ok, yaw0_rad, xy0_m)
    yaw_rot = Rotation.from_rotvec(np.outer(odo.yaw_rad, [0.0, 0.0, 1.0]))
    pose = np.empty((n, 7))
    pose[:, :2] = odo.xy_m
    pose[:, 2] = support.height_m
    pose[:, 3:] = (yaw_rot * tilt).as_quat()
    lift = np.where(support.support, 0.0, np.maximum(support.clearance_m, 0.0))
    return KinematicPose(pose_presag=pose, lift_m=lift, tilt=tilt, odometry=odo)


def _rotate_each(rot: Rotation, vectors: np.ndarray) -> np.ndarray:
    """Apply rotation n to vectors[n, l] for every l: (N, L, 3)."""
    mat = rot.as_matrix()
    return np.einsum("nij,nlj->nli", mat, vectors)
