"""The pose and statics of one walk (steps 1-6 of :mod:`pipeline.estimate.api`).

In: the :class:`~pipeline.ingest.telemetry.Telemetry` of one walk, the robot and the
telemetry's column of each of its joints (J,), the joint-state times t (N,) s, the springs,
the IMU's mounting (3,) rad if given, the start x, y (m) and heading (rad) if given. Out:
:class:`PosePass`: the :class:`Geometry` (smoothed angles, wheel centres and CoM in {R},
foot motion, the log's noise), the IMU in {R}
(:class:`~pipeline.estimate.imu_mounting.MountedImu`), the footfalls and ground
(:class:`~pipeline.estimate.ground.Ground`), the support plane
(:class:`~pipeline.estimate.support.Support`), the pre-sag pose
(:class:`~pipeline.estimate.kinematic_pose.KinematicPose`), the spring-mass statics
(:class:`~pipeline.estimate.statics_pass.StaticsPass`, eqs. 2.5-2.19), the IMU's
cross-check (:class:`~pipeline.estimate.imu_check.ImuCheck`) and the warnings, in order.

In two halves: :func:`pose_prefix` (steps 1-4, up to the pre-sag pose, which is all the next
window of a windowed estimate needs to start) and :func:`pose_pass` (steps 5-6 on it), so a
windowed estimate can chain its windows' start poses in one process and run the rest of
each window in another (:mod:`pipeline.estimate.windowed`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.estimate.ground import Ground, flattened
from pipeline.estimate.imu_check import ImuCheck, imu_check, imu_tilt_statics
from pipeline.estimate.imu_mounting import (
    MountedImu,
    imu_readings,
    mounted_imu,
    nominal_mounting_rotvec,
    refined_mounting,
)
from pipeline.estimate.kinematic_pose import KinematicPose, kinematic_pose
from pipeline.estimate.motion import FootMotion, foot_motion
from pipeline.estimate.noise import LogNoise, measure_noise
from pipeline.estimate.smoothing import smooth
from pipeline.estimate.stance import ground_and_support
from pipeline.estimate.statics_pass import ProgressFn, StaticsPass, solve_statics
from pipeline.estimate.support import Support, hovering_feet
from pipeline.ingest.telemetry import Telemetry
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.statics.springs import Springs


@dataclass(frozen=True)
class Geometry:
    """The kinematic half of an estimate (steps 1-2): joint angles q_raw (N, J) rad as
    logged and q smoothed, gap-filled; resolvable (N, L) legs with every angle known; the
    log's noise and thresholds; the IMU's readings (N, 4), (N, 3) in its own frame (NaN in its
    gaps); wheel centres (N, L, 3) and CoM (N, 3) m in {R} at the identity pose; foot motion."""

    q_raw: np.ndarray
    q: np.ndarray
    resolvable: np.ndarray
    noise: LogNoise
    imu_quat: np.ndarray
    gyro: np.ndarray
    centres: np.ndarray
    com_body: np.ndarray
    motion: FootMotion


@dataclass(frozen=True)
class PosePass:
    """Steps 1-6 of one walk (module docstring); ``warnings`` in the order they arise."""

    geometry: Geometry
    imu: MountedImu
    ground: Ground
    support: Support
    pose: KinematicPose
    statics: StaticsPass
    imu_check: ImuCheck
    warnings: tuple[str, ...]


def _yaw0(quat: np.ndarray, t_rel: np.ndarray) -> float:
    """Initial heading from the IMU attitude (N, 4) (median over the first 0.5 s), else 0."""
    have = np.isfinite(quat).all(axis=1) & (t_rel <= t_rel[0] + 0.5)
    if not have.any():
        return 0.0
    yaw = Rotation.from_quat(quat[have]).as_euler("ZYX")[:, 0]
    return float(np.angle(np.mean(np.exp(1j * yaw))))


def fill_gaps(t_s: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(N, K) ``x`` with NaN entries linearly interpolated in time per column (a column with
    no finite value becomes 0); the caller keeps its own mask of what was missing."""
    out = np.array(x, dtype=float)
    bad = ~np.isfinite(out)
    for j in np.flatnonzero(bad.any(axis=0)):  # one pass per damaged column, not per sample
        good = ~bad[:, j]
        out[:, j] = np.interp(t_s, t_s[good], out[good, j]) if good.any() else 0.0
    return out


def geometry(telemetry: Telemetry, robot: Robot, cols: np.ndarray, t: np.ndarray
              ) -> Geometry:
    """Steps 1-2 of the module docstring: the log's noise, the smoothed angles, the wheel
    centres in {R} and which feet move."""
    n = len(t)
    t_rel = t - t[0]
    q_raw = np.asarray(telemetry.q, dtype=float)[:, cols]
    resolvable = np.isfinite(q_raw).reshape(n, robot.n_legs, -1).all(axis=2)
    imu_quat, gyro = imu_readings(telemetry, t)
    noise = measure_noise(t_rel, q_raw, robot, gyro)
    q = smooth(t_rel, fill_gaps(t_rel, q_raw))
    identity = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    body = leg_kinematics(robot, identity, q, jacobians=False, gravity=False)
    centres, com_body = body.foot_world_m, body.com_world_m
    motion = foot_motion(t_rel, centres, noise.thresholds)
    return Geometry(q_raw, q, resolvable, noise, imu_quat, gyro, centres, com_body, motion)


def _stance_warnings(t: np.ndarray, grd: Ground, sup: Support, geo: Geometry) -> list[str]:
    """Warnings for a log that begins or ends with a foot in the air, and for each foot that
    rests above its ground (taken as in the air)."""
    out = []
    for when, feet in (("begins", grd.in_air_at_start),
                       ("ends", grd.off[-1] & geo.resolvable[-1])):
        if feet.any():
            legs = ", ".join(str(k + 1) for k in np.flatnonzero(feet))
            out.append(f"the log {when} with foot {legs} in the air (mid-move): its "
                       f"{'lift' if when == 'begins' else 'plant'} is not in the log")
    for leg, a, b, h in hovering_feet(t, grd.off, sup.clearance_m, geo.motion.moving,
                                      geo.noise.thresholds):
        out.append(
            f"foot {leg} rests {1000 * h:.1f} mm above its ground from "
            f"t = {a - t[0]:.1f} to {b - t[0]:.1f} s: taken as in the air")
    return out


def _invalid_warning(valid: np.ndarray, sup: Support, resolvable: np.ndarray,
                     st: StaticsPass) -> list[str]:
    """The warning naming why samples are not valid (none when all are)."""
    if not (~valid).any():
        return []
    return [
        f"{int((~valid).sum())} of {len(valid)} samples are not valid ({int((~sup.ok).sum())} "
        f"with fewer than three feet resolved on a support plane, "
        f"{int((~resolvable.all(axis=1)).sum())} with a foot whose joint angles are "
        f"unknown, {int(st.tipping.sum())} with "
        "the centre of mass outside the support polygon: the robot would tip; others "
        "without a statically stable spring-mass solution): forces and torques are NaN "
        "there and `valid` is False"]


@dataclass(frozen=True)
class PosePrefix:
    """Steps 1-4 of one walk: what fixes every sample's pre-sag pose (and so the start of the
    next window of a windowed estimate, :mod:`pipeline.estimate.windowed`): the geometry,
    the IMU in {R} before its mounting is refined, the ground, the support plane and the
    pre-sag pose (``pose.pose_presag`` (N, 7) in {W})."""

    geometry: Geometry
    imu: MountedImu
    ground: Ground
    support: Support
    pose: KinematicPose


def pose_prefix(telemetry: Telemetry, robot: Robot, cols: np.ndarray, t: np.ndarray,
                springs: Springs, imu_mounting_rotvec_rad: np.ndarray | None,
                start_xy_yaw: tuple[float, float, float] | None) -> PosePrefix:
    """Steps 1-4 (module docstring): the geometry, the IMU in {R}, the ground and support and
    the pre-sag pose (x, y, heading from ``start_xy_yaw`` at the first sample, if given; else
    0, 0 and the IMU's heading)."""
    t_rel = t - t[0]
    geo = geometry(telemetry, robot, cols, t)
    centres, lim = geo.centres, geo.noise.thresholds
    imu = mounted_imu(geo.imu_quat, geo.gyro, imu_mounting_rotvec_rad, centres,
                      geo.motion.moving, lim.plane_tol_m, nominal_mounting_rotvec(robot))
    yaw0 = _yaw0(imu.quat_xyzw, t_rel) if start_xy_yaw is None else float(start_xy_yaw[2])
    grd, sup = ground_and_support(t, centres, geo.com_body, geo.motion, geo.resolvable,
                                  imu.quat_xyzw, robot, geo.q, springs, yaw0)
    flat = flattened(centres, grd.ground_m, sup.normal_body)
    kp = kinematic_pose(flat, sup, robot.wheel_radius_m, yaw0,
                        None if start_xy_yaw is None else np.array(start_xy_yaw[:2], dtype=float))
    return PosePrefix(geo, imu, grd, sup, kp)


def pose_pass(prefix: PosePrefix, t: np.ndarray, robot: Robot, springs: Springs,
              progress: ProgressFn | None = None, ground: str = "flat") -> PosePass:
    """Steps 5-6 on :func:`pose_prefix`'s result (module docstring): the statics, the
    mounting refined on them and the IMU's cross-check (which re-solves the statics where
    the planted feet are not coplanar)."""
    t_rel = t - t[0]
    geo, grd, sup, kp = prefix.geometry, prefix.ground, prefix.support, prefix.pose
    q, centres, com_body, lim = geo.q, geo.centres, geo.com_body, geo.noise.thresholds
    st = solve_statics(robot, kp.pose_presag, q, kp.lift_m, springs,
                       sup.ok & geo.resolvable.all(axis=1), sup.support, centres, com_body,
                       progress)
    imu = refined_mounting(prefix.imu, st.base_pose, st.converged, sup.residual_m, sup.support,
                           geo.motion.moving, lim.plane_tol_m)

    def retilt(rows: np.ndarray, imu_q: np.ndarray) -> StaticsPass:
        return imu_tilt_statics(robot, kp.pose_presag, st.base_pose, imu_q, rows, q, kp.lift_m,
                                springs, sup.support, centres, com_body)

    chk = imu_check(t_rel, imu, st, sup.residual_m, lim.plane_tol_m, retilt, ground)
    return PosePass(geo, imu, grd, sup, kp, st, chk, (
        *_stance_warnings(t, grd, sup, geo), *chk.warnings,
        *_invalid_warning(chk.valid, sup, geo.resolvable, st)))
