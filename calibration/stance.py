"""The unsagged stance of each hold: where the rigid robot would stand on flat ground.

In: a :class:`~pipeline.robot.model.Robot` and hold-averaged joint angles q (H, J) rad.
Out: a :class:`Stance`: the reference base pose (H, 7) in {W}, contact points before sag
(H, L, 3) m, centre of mass (H, 3) m and the lift height of every foot (H, L) m, the
inputs of :func:`pipeline.statics.compliant.solve_compliant` (thesis 2.2.2, eq. 2.10's
Delta h).

A calibration log carries no body pose, only joint angles. The wheel centres in {R}
(forward kinematics at the identity base pose) fix the shape of the stance; the ground is
the plane z = 0 of {W}. The planted feet are those within ``LIFT_TOL_M`` of the plane fitted
(least squares) through them: starting from every foot, the foot highest above the plane
fitted through the other planted feet is dropped while it is more than ``LIFT_TOL_M`` above
it (at least three stay; each foot is left out of its own plane, so that on four feet the
lifted one is told from its diagonal opposite).
The reference pose rotates that plane level by the smallest rotation (no yaw: on flat ground
with k_xx = k_yy the spring-mass solution does not depend on heading or horizontal
position) and puts the planted wheel centres at mean height = wheel radius (their contact points
at 0). Planted feet get lift 0, the others
their height above the plane (a foot lifted less than its loaded compression still carries
load: eqs. 2.10-2.14).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.statics.pseudoinverse import MIN_LOADED_FEET

LIFT_TOL_M = 0.005
"""A foot higher than this above the plane of the others is lifted."""


@dataclass(frozen=True)
class Stance:
    """Unsagged stance of H holds (L feet), all in {W}.

    base_pose : (H, 7) reference pose of {R} (x y z qx qy qz qw), m.
    contact_world_m : (H, L, 3) contact points before sag, m.
    com_world_m : (H, 3) centre of mass, m.
    lift_m : (H, L) lift height above the ground, m (0 for a planted foot).
    planted : (H, L) bool, feet on the ground plane.
    """

    base_pose: np.ndarray
    contact_world_m: np.ndarray
    com_world_m: np.ndarray
    lift_m: np.ndarray
    planted: np.ndarray


def _plane_normals(points: np.ndarray, use: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares planes z = a x + b y + c through the ``use``d points (H, L, 3), (H, L):
    unit normals (H, 3) (z > 0) and signed heights of every point above its plane (H, L)."""
    w = use.astype(float)
    a = np.stack([points[..., 0], points[..., 1], np.ones(points.shape[:2])], axis=-1)
    aw = a * w[..., None]
    coef = np.linalg.solve(np.einsum("hli,hlj->hij", aw, a),
                           np.einsum("hli,hl->hi", aw, points[..., 2])[..., None])[..., 0]
    normal = np.stack([-coef[:, 0], -coef[:, 1], np.ones(len(coef))], axis=1)
    scale = np.linalg.norm(normal, axis=1)
    height = (points[..., 2] - np.einsum("hli,hi->hl", a, coef)) / scale[:, None]
    return normal / scale[:, None], height


def planted_feet(wheel_base_m: np.ndarray, tol_m: float = LIFT_TOL_M
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Planted-foot flags (H, L) and unit ground normals (H, 3) in {R} from the wheel centres
    (H, L, 3) in {R} (see module docstring)."""
    contact_base_m = wheel_base_m
    h, n_feet = contact_base_m.shape[:2]
    planted = np.ones((h, n_feet), dtype=bool)
    for _ in range(n_feet - MIN_LOADED_FEET):
        # each planted foot's height above the plane of the other planted feet (left out of
        # the fit: on four feet a lifted foot and its diagonal opposite lie equally far from
        # the plane fitted through all four, on opposite sides)
        height = np.full((h, n_feet), -np.inf)
        for i in range(n_feet):
            others = planted.copy()
            others[:, i] = False
            rows = planted[:, i] & (others.sum(axis=1) >= MIN_LOADED_FEET)
            if rows.any():
                height[rows, i] = _plane_normals(contact_base_m[rows], others[rows])[1][:, i]
        masked = np.where(planted, height, -np.inf)
        top = np.argmax(masked, axis=1)
        drop = masked[np.arange(h), top] > tol_m
        if not drop.any():
            break
        planted[np.flatnonzero(drop), top[drop]] = False
    normal, _ = _plane_normals(contact_base_m, planted)
    return planted, normal


def stance(robot: Robot, q_rad: np.ndarray, tol_m: float = LIFT_TOL_M) -> Stance:
    """The unsagged stance of every hold (see module docstring); q (H, J) rad."""
    q = np.atleast_2d(np.asarray(q_rad, dtype=float))
    identity = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    kin0 = leg_kinematics(robot, identity, q, jacobians=False, gravity=False)
    # wheel centres: on flat ground they lie on the plane z = wheel radius whatever the tilt
    # (the contact point hangs below the centre along world z, not along the body's z)
    planted, normal = planted_feet(kin0.foot_world_m, tol_m)
    axis = np.cross(normal, [0.0, 0.0, 1.0])
    angle = np.arctan2(np.linalg.norm(axis, axis=1), normal[:, 2])
    rotvec = axis / np.maximum(np.linalg.norm(axis, axis=1), 1e-300)[:, None] * angle[:, None]
    rot = Rotation.from_rotvec(rotvec)
    levelled = np.einsum("hij,hlj->hli", rot.as_matrix(), kin0.foot_world_m)
    z0 = (levelled[..., 2] * planted).sum(axis=1) / planted.sum(axis=1)
    pose = np.zeros((len(q), 7))
    pose[:, 2] = robot.wheel_radius_m - z0
    pose[:, 3:] = rot.as_quat()
    kin = leg_kinematics(robot, pose, q, jacobians=False, gravity=False)
    lift = np.where(planted, 0.0, np.maximum(kin.contact_world_m[..., 2], 0.0))
    return Stance(base_pose=pose, contact_world_m=kin.contact_world_m,
                  com_world_m=kin.com_world_m, lift_m=lift, planted=planted)
