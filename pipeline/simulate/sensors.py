"""Sensor models: what the robot's encoders, torque sensing, IMU and lasers report.

In: true signals from the spring-mass truth (angles rad, torques N m, attitude quaternions
x y z w, positions m, compressions m), sample times (s), the noise levels of a
:class:`~pipeline.simulate.config.SimulationConfig` and an explicitly seeded numpy Generator
per sensor. Out: the measured arrays (same shapes), plus the drawn per-joint torque bias.

Models (sigma = configured standard deviation; all noise white Gaussian, independent):
  encoders      q_meas = q + o_j + N(0, encoder_noise), o_j = +-encoder_offset (random sign,
                constant per joint: a zero offset); qdot_meas = dq/dt (finite differences of
                the true angles at the true sample times) + N(0, velocity_noise)
  torque        tau_meas = tau + b_j + N(0, torque_noise_frac tau_max_j),
                b_j ~ U(-torque_bias_frac, +torque_bias_frac) x tau_max_j, constant per joint
  attitude      q_meas = Rz(yaw_drift t) * Exp(N(0, imu_noise) per axis) * q_true * M (unit,
                w >= 0), M the IMU's mounting rotation in {R} (identity by default)
  gyro          omega_meas = omega_body (finite-differenced true attitude) + R^T [0, 0,
                yaw_drift] (the bias that integrates into the yaw drift) + N(0, gyro_noise)
  accelerometer a_meas = R^T (p_ddot - g) + N(0, accel_noise): the specific force at the IMU
                (at the IMU link's origin, p = p_R + R r_link), g = (0, 0, -9.81) m/s^2,
                p_ddot by finite differences; attitude, gyro and accelerometer are in the
                IMU frame R_link M (R_link the IMU link in {R} from the URDF)
  lasers        h_meas = z of the laser's spot on the chassis in {W} (height above the flat
                ground z = 0) + N(0, laser_noise); one laser per leg, at the rig's corners
  tires         c_meas = max(compression, 0) + N(0, compression_noise)
Every joint and IMU reading is then quantised to its configured resolution (round to the
nearest multiple; an encoder tick, an ADC step).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from calibration.rig import is_athlete
from pipeline.robot.model import GRAVITY_WORLD_M_S2, Robot
from pipeline.robot.poses import hip_azimuths_rad
from pipeline.simulate.config import SimulationConfig

CORNER_RADIUS_M = 1.375
"""Chassis corners: the hexagon ring vertices at the hip azimuths, 1.375 m from the centre."""
CORNER_Z_M = -0.30
"""Corner height in {R} (the deck bottom, 0.30 m below the hip-yaw plane)."""


def quantise(x: np.ndarray, step: float) -> np.ndarray:
    """``x`` rounded to the nearest multiple of ``step`` (unchanged for step 0)."""
    return np.round(x / step) * step if step > 0 else x


def encoder_offsets(n_joints: int, cfg: SimulationConfig, rng: np.random.Generator
                    ) -> np.ndarray:
    """(J,) constant zero offset of every encoder, rad: +-encoder_offset_deg, random sign
    (zeros, and no draw, when the offset is 0)."""
    if cfg.encoder_offset_deg == 0:
        return np.zeros(n_joints)
    return rng.choice([-1.0, 1.0], n_joints) * np.deg2rad(cfg.encoder_offset_deg)


def measure_joints(q_rad: np.ndarray, t_s: np.ndarray, cfg: SimulationConfig,
                   rng: np.random.Generator, offset_rad: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Encoder positions (N, J) rad and velocities (N, J) rad/s from true angles (N, J);
    ``offset_rad`` (J,) the encoders' zero offsets (:func:`encoder_offsets`, default 0)."""
    sigma = np.deg2rad(cfg.encoder_noise_deg)
    pos = q_rad + rng.normal(0.0, 1.0, q_rad.shape) * sigma
    if offset_rad is not None:
        pos = pos + offset_rad
    vel_true = np.gradient(q_rad, t_s, axis=0) if len(t_s) > 1 else np.zeros_like(q_rad)
    vel = vel_true + rng.normal(0.0, 1.0, q_rad.shape) * np.deg2rad(cfg.velocity_noise_deg_s)
    return (quantise(pos, cfg.encoder_resolution_rad),
            quantise(vel, cfg.velocity_resolution_rad_s))


def torque_bias(tau_max_nm: np.ndarray, cfg: SimulationConfig,
                rng: np.random.Generator) -> np.ndarray:
    """(J,) constant bias of every joint's torque sensing, N m."""
    return rng.uniform(-1.0, 1.0, tau_max_nm.shape) * cfg.torque_bias_frac * tau_max_nm


def measure_torques(tau_nm: np.ndarray, tau_max_nm: np.ndarray, bias_nm: np.ndarray,
                    cfg: SimulationConfig, rng: np.random.Generator) -> np.ndarray:
    """Indirect torque sensing (N, J) N m: truth + per-joint bias + noise."""
    noise = rng.normal(0.0, 1.0, tau_nm.shape) * cfg.torque_noise_frac * tau_max_nm
    return quantise(tau_nm + bias_nm[None, :] + noise, cfg.torque_resolution_nm)


def body_rates(quat_xyzw: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """(M, 3) body-frame angular velocity rad/s by central differences of attitudes (M, 4)."""
    m = len(t_s)
    if m < 2:
        return np.zeros((m, 3))
    rot = Rotation.from_quat(quat_xyzw)
    lo = np.r_[0, np.arange(m - 2), m - 2]
    hi = np.r_[1, np.arange(2, m), m - 1]
    rel = (rot[lo].inv() * rot[hi]).as_rotvec()
    # the relative rotation is expressed in the earlier sample's body frame; move it to the
    # sample's own frame (a second-order correction, negligible for slow motion)
    rel = (rot[np.arange(m)].inv() * rot[lo]).apply(rel)
    return rel / (t_s[hi] - t_s[lo])[:, None]


def measure_imu(quat_xyzw: np.ndarray, pos_world_m: np.ndarray, t_s: np.ndarray,
                cfg: SimulationConfig, rng: np.random.Generator, *,
                link_rot_base: np.ndarray | None = None,
                link_pos_base_m: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """IMU attitude (M, 4), gyro (M, 3) rad/s, accelerometer (M, 3) m/s^2 from the true
    attitude (M, 4) and position (M, 3) of {R} at the IMU sample times ``t_s`` (M,) s.

    The IMU sits on the robot's IMU link: its frame in {R} is ``link_rot_base`` (3, 3)
    (default identity) at ``link_pos_base_m`` (3,) m (default the origin of {R}), then the
    configured mounting rotation M on top. It reports the attitude of its own frame
    (R R_link M), the body rates in its frame and the specific force at its origin
    (``p + R r_link`` differentiated twice)."""
    m = len(t_s)
    rot = Rotation.from_quat(quat_xyzw)
    drift_rate = np.deg2rad(cfg.yaw_drift_deg_s)
    drift = Rotation.from_rotvec(np.outer(t_s, [0.0, 0.0, drift_rate]))
    att_noise = Rotation.from_rotvec(rng.normal(0.0, 1.0, (m, 3)) * np.deg2rad(cfg.imu_noise_deg))
    mount_deg = (cfg.imu_mount_roll_deg, cfg.imu_mount_pitch_deg, cfg.imu_mount_yaw_deg)
    link = None if link_rot_base is None or np.allclose(link_rot_base, np.eye(3), rtol=0.0,
                                                        atol=1e-12) \
        else Rotation.from_matrix(link_rot_base)
    mount: Rotation | None = None  # the IMU frame in {R} (None: {R} itself, ATHLETE's IMU)
    if any(mount_deg):
        mount = Rotation.from_euler("xyz", mount_deg, degrees=True)
    if link is not None:
        mount = link if mount is None else link * mount
    if mount is not None:  # a mounted IMU reports its own frame's attitude (default: {R})
        meas = (drift * att_noise * rot * mount).as_quat()
    else:
        meas = (drift * att_noise * rot).as_quat()
    meas = np.where(meas[:, 3:4] < 0, -meas, meas)
    meas = quantise(meas, cfg.quaternion_resolution)
    gyro_bias = rot.inv().apply(np.tile([0.0, 0.0, drift_rate], (m, 1)))
    gyro = body_rates(quat_xyzw, t_s) + gyro_bias
    gyro += rng.normal(0.0, 1.0, (m, 3)) * np.deg2rad(cfg.gyro_noise_deg_s)
    pos_imu = pos_world_m
    if link_pos_base_m is not None and np.any(link_pos_base_m):
        pos_imu = pos_world_m + rot.apply(np.tile(link_pos_base_m, (m, 1)))
    if m > 2:
        acc_world = np.gradient(np.gradient(pos_imu, t_s, axis=0), t_s, axis=0)
    else:
        acc_world = np.zeros((m, 3))
    accel = rot.inv().apply(acc_world - GRAVITY_WORLD_M_S2)
    accel += rng.normal(0.0, 1.0, (m, 3)) * cfg.accel_noise_m_s2
    if mount is not None:  # body rates and specific force in the IMU frame too
        gyro, accel = mount.inv().apply(gyro), mount.inv().apply(accel)
    return (meas, quantise(gyro, cfg.gyro_resolution_rad_s),
            quantise(accel, cfg.accel_resolution_m_s2))


def corner_points_base_m(robot: Robot) -> np.ndarray:
    """(L, 3) the simulator's default laser spots in {R}, corner k by leg k: ATHLETE's chassis
    corners (ring vertices at the hip azimuths, CORNER_RADIUS_M out, CORNER_Z_M down); on
    another robot the origin of each leg's first joint (its hip). A rig file says where a
    real robot's lasers are (``swaylab simulate --rig``)."""
    if not is_athlete(robot):
        return np.array(robot.placement_pos_m[:, 0], dtype=float)
    az = hip_azimuths_rad(robot)
    return np.stack([CORNER_RADIUS_M * np.cos(az), CORNER_RADIUS_M * np.sin(az),
                     np.full(az.shape, CORNER_Z_M)], axis=1)


def corner_heights(robot: Robot, base_pose: np.ndarray,
                   corners_base_m: np.ndarray | None = None) -> np.ndarray:
    """(N, C) true height above the ground z = 0 of every laser spot ``corners_base_m``
    (C, 3) in {R} (default :func:`corner_points_base_m`) at base poses (N, 7), m."""
    corners = corner_points_base_m(robot) if corners_base_m is None else corners_base_m
    rot = Rotation.from_quat(base_pose[:, 3:]).as_matrix()
    pts = base_pose[:, None, :3] + np.einsum("nij,lj->nli", rot, corners)
    return pts[..., 2]


def measure_ranges(true_m: np.ndarray, sigma_m: float, rng: np.random.Generator) -> np.ndarray:
    """Laser / compression readings (K,) m: truth + N(0, sigma_m)."""
    return true_m + rng.normal(0.0, 1.0, true_m.shape) * sigma_m
