"""The IMU's cross-check of the kinematic attitude, and where the IMU carries the attitude.

In: sample times t (N,) s from the start, the :class:`~pipeline.estimate.imu_mounting.
MountedImu` (attitude (N, 4) and gyro (N, 3) in {R}), the
:class:`~pipeline.estimate.statics_pass.StaticsPass` solved with the kinematic pose, the
support plane's residual (N,) m and the log's plane tolerance (m), and ``retilt``: the
statics of some rows solved again with a given pre-sag attitude. Out: :class:`ImuCheck`:
the sagged base pose (N, 7) {W}, ``valid`` (N,), the tilt disagreement (N,) rad between the
kinematic and the smoothed IMU body z axes, where it is flagged (N,), where the tilt is the
IMU's (N,), the yaw drift (rad/s, the gyro's z bias) and the warnings.

The IMU (thesis §7.2 took the attitude from it) is smoothed by
:func:`~pipeline.estimate.attitude.smooth_attitude`; where the planted feet are not coplanar
the kinematics cannot decide the tilt and the statics are solved again with the IMU's
(:func:`imu_tilt_statics`, the sag rotation taken off); with ``ground`` ``slope`` (or
``auto`` when the log shows a slope: :func:`pipeline.estimate.terrain.slope_choice`) so are
the coplanar stances the IMU sees tilted beyond its own noise: the support plane is a slope
(thesis §7.5.4; the IMU's mounting must then be given, a mounting measured from the log
absorbs a constant slope, and a wrong one is read as a slope), those whose level-support
statics failed included (the slope taken as level moves the CoM's projection downhill, out of
a narrow support such as a quadruped's three feet); where the statics have no solution
the IMU's attitude stands in. A disagreement is flagged beyond ``TILT_FLAG_FACTOR``
(Rayleigh-equivalent) sigmas of its own scatter and of the smoother's tilt sigma.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.estimate.attitude import smooth_attitude, tilt_angle_between
from pipeline.estimate.imu_mounting import MountedImu
from pipeline.estimate.statics_pass import StaticsPass, replace_rows, solve_statics
from pipeline.estimate.terrain import slope_choice
from pipeline.robot.model import Robot
from pipeline.statics.springs import Springs

TILT_FLAG_FACTOR = 4.5
"""Tilt disagreement flagged beyond this many (Rayleigh-equivalent) sigmas of its own scatter
(and of the smoother's own tilt sigma)."""
TILT_FLOOR_RAD = float(np.radians(0.03))
"""...and never below 0.03 deg (1.6 mm over a 3 m support: the IMU's own accuracy class).
Planted wheel centres further than the log's ``Thresholds.plane_tol_m`` from their plane:
the ground is not flat there (:mod:`pipeline.estimate.noise`)."""

RetiltFn = Callable[[np.ndarray, np.ndarray], StaticsPass]
"""``retilt(rows, imu_quat)``: the statics of ``rows`` (M,) int with the pre-sag tilt taken
from the smoothed IMU attitude ``imu_quat`` (N, 4) (:func:`imu_tilt_statics`)."""


@dataclass(frozen=True)
class ImuCheck:
    """base_pose (N, 7) sagged pose {W} (the IMU's attitude where not valid); valid (N,);
    tilt_disagreement_rad (N,) (NaN where not valid or no IMU reading); tilt_flagged (N,);
    from_imu (N,): the tilt is the IMU's (uneven ground); yaw_drift_rad_s (None without an
    IMU); warnings, in order; sloped: the coplanar support was read as a slope where the IMU
    sees it tilted; ground: the evidence of :func:`~pipeline.estimate.terrain.slope_choice`."""

    base_pose: np.ndarray
    valid: np.ndarray
    tilt_disagreement_rad: np.ndarray
    tilt_flagged: np.ndarray
    from_imu: np.ndarray
    yaw_drift_rad_s: float | None
    warnings: tuple[str, ...]
    sloped: bool = False
    ground: dict[str, Any] = field(default_factory=dict)


def imu_tilt_statics(robot: Robot, pose_presag: np.ndarray, pose_sagged: np.ndarray,
                     imu_quat: np.ndarray, rows: np.ndarray, q: np.ndarray, lift_m: np.ndarray,
                     springs: Springs, support: np.ndarray, centres: np.ndarray,
                     com_body: np.ndarray) -> StaticsPass:
    """Statics of ``rows`` with the pre-sag tilt taken from the IMU: the smoothed IMU attitude
    is of the sagged body, so the sag rotation S found with the kinematic tilt is taken off,
    R_pre = S^-1 R_imu, keeping the odometry's heading and the body's x, y, z."""
    pre = Rotation.from_quat(pose_presag[rows, 3:])
    sag = Rotation.from_quat(pose_sagged[rows, 3:]) * pre.inv()
    euler = (sag.inv() * Rotation.from_quat(imu_quat[rows])).as_euler("ZYX")
    euler[:, 0] = pre.as_euler("ZYX")[:, 0]
    pose = pose_presag[rows].copy()
    pose[:, 3:] = Rotation.from_euler("ZYX", euler).as_quat()
    return solve_statics(robot, pose, q[rows], lift_m[rows], springs,
                         np.ones(rows.size, dtype=bool), support[rows], centres[rows],
                         com_body[rows])


def _flag_threshold(tilt_dis: np.ndarray, tilt_sigma_rad: np.ndarray) -> np.ndarray:
    """(N,) rad: beyond ``TILT_FLAG_FACTOR`` sigmas of the disagreement's own scatter (its
    median over the Rayleigh median 1.1774) and of the smoother's tilt sigma (N,)."""
    med = float(np.nanmedian(tilt_dis))
    return np.maximum(max(TILT_FLAG_FACTOR * med / 1.1774, TILT_FLOOR_RAD),
                      TILT_FLAG_FACTOR * tilt_sigma_rad)


def imu_check(t_rel: np.ndarray, imu: MountedImu, st: StaticsPass, residual_m: np.ndarray,
              plane_tol_m: float, retilt: RetiltFn, ground: str = "flat") -> ImuCheck:
    """The cross-check (module docstring). The rows of ``st`` re-solved with the IMU's tilt
    are overwritten in place (:func:`~pipeline.estimate.statics_pass.replace_rows`).
    ``ground``: ``flat``, ``slope`` or ``auto`` (:mod:`pipeline.estimate.terrain`)."""
    n = len(t_rel)
    valid = st.converged
    base_pose = st.base_pose.copy()
    tilt_dis = np.full(n, np.nan)
    tilt_flag = np.zeros(n, dtype=bool)
    from_imu = np.zeros(n, dtype=bool)
    none = slope_choice(ground, tilt_dis, tilt_dis, np.zeros(n, dtype=bool), "none")[1]
    if not imu.has_imu:
        return ImuCheck(base_pose, valid, tilt_dis, tilt_flag, from_imu, None, (
            "no IMU attitude in the log: pose from kinematics only "
            "(no tilt cross-check, no yaw-drift estimate)",), ground=none)
    imu_quat = imu.quat_xyzw
    kin_yaw = Rotation.from_quat(base_pose[:, 3:]).as_euler("ZYX")[:, 0]
    att = smooth_attitude(t_rel, imu_quat, imu.gyro_rad_s, np.where(valid, kin_yaw, np.nan))
    if att is None:
        return ImuCheck(base_pose, valid, tilt_dis, tilt_flag, from_imu, None, (), ground=none)
    warnings: list[str] = []
    imu_q = att.quaternions()
    tilt_dis = np.where(valid, tilt_angle_between(base_pose[:, 3:], imu_q), np.nan)
    if valid.any():
        tilt_flag = valid & (tilt_dis > _flag_threshold(tilt_dis, att.tilt_sigma_rad))
    read = np.isfinite(imu_quat).all(axis=1)  # no IMU tilt from inside an IMU gap
    off_plane = residual_m > plane_tol_m
    sloped = np.zeros(n, dtype=bool)
    # a coplanar support the IMU sees tilted beyond the IMU's own noise is a slope (a
    # constant disagreement would set the scatter-based threshold)
    own = np.maximum(TILT_FLOOR_RAD, TILT_FLAG_FACTOR * att.tilt_sigma_rad)
    coplanar = valid & read & ~off_plane
    use_slope, evidence = slope_choice(ground, tilt_dis, own, coplanar,
                                       str(imu.mounting.get("source", "none")))
    if use_slope:
        # also where the statics failed under the level-support assumption: a slope taken as
        # level moves the CoM's projection downhill, out of a narrow support (a quadruped's
        # three feet), though the robot stands
        posed = np.isfinite(base_pose).all(axis=1)
        tilt_any = np.full(n, np.nan)
        tilt_any[posed] = tilt_angle_between(base_pose[posed, 3:], imu_q[posed])
        sloped = posed & read & ~off_plane & (np.nan_to_num(tilt_any) > own)
        off_plane = off_plane | sloped
    uneven = np.flatnonzero((valid & read & off_plane) | sloped)
    if uneven.size:  # the planted feet are not coplanar: the IMU gives the tilt
        imu_tilted = retilt(uneven, imu_q)
        replace_rows(st, uneven, imu_tilted)
        from_imu[uneven] = imu_tilted.converged
        valid = st.converged
        base_pose = st.base_pose.copy()
        tilt_dis = np.where(valid, tilt_angle_between(base_pose[:, 3:], imu_q), np.nan)
        tilt_flag &= valid & ~from_imu
        if sloped.any():
            warnings.append(f"the support plane is inclined (a slope) at {int(sloped.sum())} "
                            "samples: the body tilt there is the IMU's (sag removed)")
        bumpy = uneven[~sloped[uneven]]
        if bumpy.size:
            warnings.append(
                f"the planted feet are not coplanar (by up to "
                f"{1000 * float(residual_m[bumpy].max()):.1f} mm) at {bumpy.size} "
                "samples: uneven ground; the body tilt there is the IMU's (sag removed)")
    base_pose[~valid, 3:] = imu_q[~valid]  # the IMU carries the attitude there
    no_reading = ~read  # an IMU gap: nothing to compare
    tilt_dis[no_reading] = np.nan
    tilt_flag &= ~no_reading
    if tilt_flag.any():
        warnings.append(
            f"kinematic and IMU tilt disagree beyond their noise at {int(tilt_flag.sum())}"
            f" samples (max {np.degrees(np.nanmax(tilt_dis)):.3f} deg): uneven ground, "
            "a slipping foot or an IMU fault there")
    return ImuCheck(base_pose, valid, tilt_dis, tilt_flag, from_imu,
                    float(att.gyro_bias_rad_s[2]), tuple(warnings), use_slope, evidence)
