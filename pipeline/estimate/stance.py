"""The stance of every sample: footfalls with their ground heights and the support plane.

In: sample times t (N,) s, wheel centres (N, L, 3) and centre of mass (N, 3) in {R} (the
kinematics at the identity base pose), the :class:`~pipeline.estimate.motion.FootMotion`
flags, the feet whose angles are known (N, L), the IMU attitude (N, 4) x y z w (NaN where
absent), the robot, smoothed joint angles (N, J), springs and the initial heading (rad).
Out: the :class:`~pipeline.estimate.ground.Ground` (footfalls, ground heights, swing phases)
and the :class:`~pipeline.estimate.support.Support` of the planted feet, each lowered by its
ground height.

The first stance's ground heights (thesis §5.3.5: a first stance on uneven ground too) are
measured along the pre-sag vertical: the IMU's attitude over the first stance with the sag
rotation S of the spring-mass statics taken off, R_pre = S^-1 R_imu (eqs. 2.5-2.14); without
an IMU, or when the first stance's feet are coplanar within ``PLANE_TOL_M``, the first stance
is flat ground (the plane of its feet). Every later footfall's height is measured at its
touchdown (:func:`~pipeline.estimate.ground.track_footfalls`).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.estimate.ground import (
    SMOOTH_S,
    Ground,
    first_stance_heights,
    first_stance_rows,
    flattened,
    track_footfalls,
)
from pipeline.estimate.kinematic_pose import kinematic_pose
from pipeline.estimate.motion import FootMotion
from pipeline.estimate.statics_pass import solve_statics
from pipeline.estimate.support import Support, support_plane
from pipeline.robot.model import Robot
from pipeline.statics.springs import Springs

PLANE_TOL_M = 1e-3
"""Planted wheel centres further than this from their plane: the ground is not flat there
(a first stance within it is flat ground; elsewhere the IMU gives the tilt)."""


def ground_and_support(t: np.ndarray, centres: np.ndarray, com_body: np.ndarray,
                       motion: FootMotion, resolvable: np.ndarray, imu_quat_xyzw: np.ndarray,
                       robot: Robot, q: np.ndarray, springs: Springs, yaw0: float
                       ) -> tuple[Ground, Support]:
    """Footfalls with their ground heights and the support plane of the planted feet (each
    lowered by its ground height: :mod:`pipeline.estimate.ground`). The first stance's
    heights are measured along the pre-sag vertical: the IMU's attitude over the first
    stance with the sag rotation found by the spring-mass statics taken off (without an
    IMU, or when the first stance's feet are coplanar within ``PLANE_TOL_M``, the first
    stance is taken as flat ground: the plane of its feet)."""
    rows = first_stance_rows(motion, resolvable)
    c0 = np.median(centres[rows], axis=0)
    r = robot.wheel_radius_m
    n_eff = max(1.0, float(rows.sum()) * float(np.median(np.diff(t))) / SMOOTH_S)

    def flat_sigma(planted: np.ndarray | None = None) -> np.ndarray:
        """Scatter of the first stance's heights over its samples, as a standard error."""
        each = np.array([first_stance_heights(c, planted=planted) for c in centres[rows]])
        return np.asarray(each.std(axis=0) / np.sqrt(n_eff))

    grd = track_footfalls(t, centres, motion, resolvable, first_stance_heights(c0),
                          flat_sigma())
    if grd.in_air_at_start.any():  # a log begun mid-move: those feet define no ground
        grd = track_footfalls(t, centres, motion, resolvable,
                              first_stance_heights(c0, planted=~grd.in_air_at_start),
                              flat_sigma(~grd.in_air_at_start))
    sup = _support(centres, grd, r)
    quat = imu_quat_xyzw[rows]
    have = np.isfinite(quat).all(axis=1)
    heights0 = first_stance_heights(c0, planted=~grd.in_air_at_start)[~grd.in_air_at_start]
    # no foot planted at the start (a log begun mid-move on every foot): nothing to tilt by
    coplanar = heights0.size == 0 or float(np.abs(heights0).max()) <= PLANE_TOL_M
    if have.sum() >= 3 and sup.ok[rows].all() and not coplanar:
        kp = kinematic_pose(flattened(centres[rows], grd.ground_m[rows], sup.normal_body[rows]),
                            _sub(sup, rows), r, yaw0)
        st = solve_statics(robot, kp.pose_presag, q[rows], kp.lift_m, springs,
                           np.ones(int(rows.sum()), dtype=bool), sup.support[rows],
                           centres[rows], com_body[rows])
        if st.converged[have].any():
            ok = have & st.converged
            sag = Rotation.from_quat(st.base_pose[ok, 3:]) * Rotation.from_quat(
                kp.pose_presag[ok, 3:]).inv()
            up_w = (sag.inv() * Rotation.from_quat(quat[ok])).inv().apply([0.0, 0.0, 1.0])
            planted = ~grd.in_air_at_start
            heights = first_stance_heights(c0, up_w.mean(axis=0), planted)
            each = np.array([first_stance_heights(c0, u, planted) for u in up_w])
            sigma = each.std(axis=0) / np.sqrt(n_eff) if len(up_w) > 1 else 0.0
            grd = track_footfalls(t, centres, motion, resolvable, heights, sigma)
            sup = _support(centres, grd, r)
    return grd, sup


def _support(centres: np.ndarray, grd: Ground, wheel_radius_m: float) -> Support:
    """The support plane of the lowered planted wheel centres (lowered along {R} z, then
    along the plane's own normal)."""
    sup = support_plane(flattened(centres, grd.ground_m), grd.off, wheel_radius_m)
    return support_plane(flattened(centres, grd.ground_m, sup.normal_body), grd.off,
                         wheel_radius_m)


def _sub(sup: Support, rows: np.ndarray) -> Support:
    return Support(**{k: getattr(sup, k)[rows] for k in sup.__dataclass_fields__})
