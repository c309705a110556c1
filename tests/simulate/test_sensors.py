"""Sensor noise, biases and clocks have the statistics the configuration asks for."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.robot.model import Robot
from pipeline.simulate.config import SimulationConfig
from pipeline.simulate.run import Simulation
from pipeline.simulate.sensors import body_rates, quantise


def _still(sim: Simulation) -> np.ndarray:
    return sim.schedule.is_still(sim.joint_clock.t_s)


def test_encoder_noise_from_static_segments(tiny_sim: Simulation) -> None:
    cfg = SimulationConfig(**tiny_sim.meta["config"])
    js = tiny_sim.streams.joint_states
    sigma = np.deg2rad(cfg.encoder_noise_deg)
    # without the truth: spread of each joint about its mean within every still window
    t = tiny_sim.joint_clock.t_s
    resid = []
    for a, b in tiny_sim.schedule.still_windows():
        rows = (t > a + 0.05) & (t < b - 0.05)
        if rows.sum() > 20:
            seg = js.position[rows]
            resid.append((seg - seg.mean(axis=0)).ravel() * np.sqrt(rows.sum() / (rows.sum() - 1)))
    est = np.concatenate(resid).std()
    assert abs(est / sigma - 1) < 0.05
    # with the truth, over the whole run, per joint
    err = js.position - tiny_sim.truth.q
    assert np.abs(err.mean()) < 4 * sigma / np.sqrt(err.size)
    assert np.all(np.abs(err.std(axis=0) / sigma - 1) < 0.2)
    # the velocity is the finite-differenced truth plus its noise
    vel_err = js.velocity - np.gradient(tiny_sim.truth.q, tiny_sim.joint_clock.t_s, axis=0)
    assert abs(vel_err.std() / np.deg2rad(cfg.velocity_noise_deg_s) - 1) < 0.05


def test_torque_bias_is_recovered_from_static_segments(tiny_sim: Simulation,
                                                       athlete: Robot) -> None:
    cfg = SimulationConfig(**tiny_sim.meta["config"])
    js = tiny_sim.streams.joint_states
    still = _still(tiny_sim)
    bias_true = np.array(tiny_sim.meta["torque_bias_nm"])
    err = js.effort[still] - tiny_sim.truth.tau[still]
    bias_est = err.mean(axis=0)
    noise = cfg.torque_noise_frac * athlete.tau_max_nm
    assert np.all(np.abs(bias_est - bias_true) < 5 * noise / np.sqrt(still.sum()))
    # the bias is within +-10 % tau_max and actually spread over that range
    frac = bias_true / athlete.tau_max_nm
    assert np.abs(frac).max() <= cfg.torque_bias_frac
    assert np.abs(frac).max() > 0.08 and frac.min() < 0 < frac.max()
    assert np.all(np.abs((err - bias_est).std(axis=0) / noise - 1) < 0.2)


def test_imu_attitude_noise_and_yaw_drift(tiny_sim: Simulation) -> None:
    cfg = SimulationConfig(**tiny_sim.meta["config"])
    imu = tiny_sim.streams.imu
    assert imu is not None
    t = tiny_sim.imu_clock.t_s
    err = Rotation.from_quat(imu.orientation_xyzw) * Rotation.from_quat(
        tiny_sim.imu_base_pose[:, 3:]).inv()
    rv = err.as_rotvec()
    slope = np.polyfit(t, rv[:, 2], 1)[0]
    assert abs(np.rad2deg(slope) / cfg.yaw_drift_deg_s - 1) < 0.2
    undrift = Rotation.from_rotvec(np.outer(-t, [0, 0, np.deg2rad(cfg.yaw_drift_deg_s)])) * err
    noise = np.rad2deg(undrift.as_rotvec())
    assert np.all(np.abs(noise.std(axis=0) / cfg.imu_noise_deg - 1) < 0.06)
    assert np.all(np.abs(noise.mean(axis=0)) < 0.005)
    np.testing.assert_allclose(np.linalg.norm(imu.orientation_xyzw, axis=1), 1.0, atol=1e-5)


def test_gyro_and_accelerometer_at_rest(tiny_sim: Simulation) -> None:
    cfg = SimulationConfig(**tiny_sim.meta["config"])
    imu = tiny_sim.streams.imu
    assert imu is not None
    t = tiny_sim.imu_clock.t_s
    still = tiny_sim.schedule.is_still(t)
    gyro = np.rad2deg(imu.angular_velocity[still])
    # at rest the gyro reads its z bias (the drift rate) plus noise
    se = cfg.gyro_noise_deg_s / np.sqrt(len(gyro))
    assert abs(gyro[:, 2].mean() - cfg.yaw_drift_deg_s) < 4 * se
    assert np.all(np.abs(gyro[:, :2].mean(axis=0)) < 4 * se)
    assert np.all(np.abs(gyro.std(axis=0) / cfg.gyro_noise_deg_s - 1) < 0.08)
    # the accelerometer reads the gravity reaction in the body frame
    rot = Rotation.from_quat(tiny_sim.imu_base_pose[still, 3:])
    expected = rot.inv().apply([0.0, 0.0, 9.81])
    acc_err = imu.linear_acceleration[still] - expected
    assert np.all(np.abs(acc_err.mean(axis=0)) < 0.005)
    assert np.all(np.abs(acc_err.std(axis=0) / cfg.accel_noise_m_s2 - 1) < 0.08)


def test_body_rates_of_a_constant_rotation() -> None:
    t = np.linspace(0.0, 2.0, 201) + np.random.default_rng(0).normal(0, 1e-4, 201)
    omega = np.array([0.02, -0.01, 0.05])  # body frame, rad/s
    rot = Rotation.from_euler("z", 0.3) * Rotation.from_rotvec(np.outer(t, omega))
    np.testing.assert_allclose(body_rates(rot.as_quat(), t), np.tile(omega, (201, 1)),
                               atol=1e-9)


def test_quantisation_is_far_below_the_noise() -> None:
    cfg = SimulationConfig()
    x = np.random.default_rng(1).normal(0, 1, 10000)
    assert np.array_equal(quantise(x, 0.0), x)
    assert np.abs(quantise(x, cfg.encoder_resolution_rad) - x).max() <= (
        cfg.encoder_resolution_rad / 2)
    # an encoder tick is < 1/10 of the encoder noise, a torque step < 1/10 of its noise
    assert cfg.encoder_resolution_rad < 0.1 * np.deg2rad(cfg.encoder_noise_deg)
    assert cfg.torque_resolution_nm < 0.1 * cfg.torque_noise_frac * 497.0


def test_clocks(tiny_sim: Simulation) -> None:
    cfg = SimulationConfig(**tiny_sim.meta["config"])
    js = tiny_sim.streams.joint_states
    imu = tiny_sim.streams.imu
    assert imu is not None
    # joint states at 50 Hz; truth t is their header stamp; log time is later
    dt = np.diff(js.header_stamp_ns) * 1e-9
    assert abs(np.median(dt) - 1 / cfg.joint_rate_hz) < 1e-4
    assert dt.min() > 0
    # (float64 seconds near 1.7e9 s resolve 0.24 us)
    np.testing.assert_allclose(tiny_sim.truth.t, js.header_stamp_ns * 1e-9, rtol=0, atol=5e-7)
    lat = (js.log_time_ns - js.header_stamp_ns) * 1e-9
    assert lat.min() >= cfg.latency_s - 1e-9
    assert abs(lat.mean() - cfg.latency_s - cfg.latency_jitter_s) < 2e-4
    # IMU at 100 Hz on its own clock: rate skew and offset as configured
    idt = np.diff(imu.header_stamp_ns) * 1e-9
    assert abs(np.median(idt) - 1 / cfg.imu_rate_hz) < 2e-5
    t_true = tiny_sim.imu_clock.t_s
    offset = (imu.header_stamp_ns - cfg.t0_ns) * 1e-9 - t_true * (1 + cfg.imu_skew_ppm * 1e-6)
    assert abs(offset.mean() - cfg.imu_offset_s) < 1e-5
    assert abs(offset.std() / cfg.imu_jitter_s - 1) < 0.1
    skew = np.polyfit(t_true, (imu.header_stamp_ns - cfg.t0_ns) * 1e-9, 1)[0] - 1
    assert abs(skew * 1e6 - cfg.imu_skew_ppm) < 5
    assert not np.array_equal(imu.header_stamp_ns, imu.log_time_ns)
