"""Runs made other ways than the default routine: the simulator's options for them keep
today's defaults, and do what they say (shared laser stamps, IMU mounting, other poses); the
two-stage tire model is chosen when the residuals reject the linear one."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from calibration import calibrate
from pipeline.ingest import ingest
from pipeline.robot.model import Robot
from pipeline.simulate.calibration_routine import calibration_plan
from pipeline.simulate.config import SimulationConfig
from pipeline.simulate.output import write_simulation
from pipeline.simulate.run import simulate
from pipeline.simulate.sensors import measure_imu
from pipeline.statics.springs import Springs
from tests.calibration.conftest import Run


def test_new_simulator_options_default_to_todays_behaviour() -> None:
    cfg = SimulationConfig().to_dict()
    assert not {"range_shared_stamp", "imu_mount_yaw_deg"} & set(cfg)
    assert SimulationConfig(range_shared_stamp=True).to_dict()["range_shared_stamp"] is True


def test_six_lasers_sharing_one_stamp_are_six_readings(other_run: Run) -> None:
    corners = other_run.telemetry.corner_heights
    assert sorted(corners) == [1, 2, 3, 4, 5, 6]
    stamps = [corners[k].t for k in range(1, 7)]
    assert all(np.array_equal(stamps[0], s) for s in stamps[1:])  # one stamp per round
    # 3 Hz rounds over 1.6 s holds, from 0.5 s in: every hold has its readings
    assert stamps[0].size >= 28 * 3


def test_imu_mounting_rotates_the_reported_attitude() -> None:
    t = np.linspace(0, 1, 11)
    truth = Rotation.from_euler("xyz", np.c_[0.01 * t, -0.02 * t, 0.3 * t]).as_quat()
    quiet = {"imu_noise_deg": 0.0, "yaw_drift_deg_s": 0.0, "gyro_noise_deg_s": 0.0,
             "accel_noise_m_s2": 0.0, "quaternion_resolution": 0.0}
    plain, _, _ = measure_imu(truth, np.zeros((11, 3)), t, SimulationConfig(**quiet),
                              np.random.default_rng(0))
    mounted, _, acc = measure_imu(truth, np.zeros((11, 3)), t, SimulationConfig(
        **quiet, imu_mount_roll_deg=1.0, imu_mount_yaw_deg=-3.0), np.random.default_rng(0))
    mount = Rotation.from_euler("xyz", [1.0, 0.0, -3.0], degrees=True)
    expect = Rotation.from_quat(plain) * mount
    assert (Rotation.from_quat(mounted).inv() * expect).magnitude().max() < 1e-12
    # the accelerometer at rest reads gravity in the IMU frame
    up_imu = (Rotation.from_quat(mounted).inv()).apply([0.0, 0.0, 9.81])
    np.testing.assert_allclose(acc, up_imu, atol=2e-3)


def test_routine_parameters_move_the_poses(athlete: Robot) -> None:
    plan = calibration_plan(athlete, height_m=1.9, height_step_m=0.1, asymmetric=False,
                            legs=(2,))
    heights = [m.goal.base_pose[2] for m in plan.moves if m.kind == "shift"]
    np.testing.assert_allclose(heights, [1.8, 2.0, 1.9])
    assert [(m.kind, m.leg) for m in plan.moves if m.kind != "shift"] == [("lift", 2),
                                                                          ("plant", 2)]
    default = calibration_plan(athlete)
    assert len(default.moves) == 27 and default.sequence == (1, 2, 3, 4, 5, 6)


@pytest.fixture(scope="module")
def two_stage_run(athlete: Robot, tmp_path_factory: pytest.TempPathFactory) -> Run:
    """Two-stage tires breaking at 1700 N (inside the loads of a 100 kg-payload routine)."""
    robot = athlete.with_payload(100.0)
    k1 = 39000.0 * (1.0 + 0.2 * np.random.default_rng(5).uniform(-1, 1, 6))
    springs = Springs.create(6, k1, k1, k1, k_zz2=120000.0, f_break_n=1700.0)
    sim = simulate(robot, calibration_plan(robot), springs, SimulationConfig(seed=9))
    path = tmp_path_factory.mktemp("two") / "two.mcap"
    write_simulation(sim, path, "mcap")
    return Run(path, ingest(path), springs, 100.0)


def test_two_stage_model_is_chosen_when_the_linear_one_fails(athlete: Robot,
                                                             two_stage_run: Run) -> None:
    run = two_stage_run
    linear = calibrate(run.telemetry, athlete, model="linear", payload_kg=100.0)
    assert linear.chi2 / linear.dof > 20 and any("does not fit" in w for w in linear.warnings)
    cal = calibrate(run.telemetry, athlete, payload_kg=100.0)
    assert cal.model == "two_stage" and cal.identifiable and cal.chi2 / cal.dof < 1.6
    err = cal.springs.k_zz_n_per_m / run.springs.k_zz_n_per_m - 1
    assert np.abs(err).max() < 0.015
    assert cal.springs.k_zz2_n_per_m is not None and cal.springs.f_break_n is not None
    assert cal.k_zz2_sigma_n_per_m is not None and cal.f_break_sigma_n is not None
    assert abs(cal.springs.k_zz2_n_per_m[0] - 120000.0) < 4 * cal.k_zz2_sigma_n_per_m
    assert abs(cal.springs.f_break_n[0] - 1700.0) < 4 * cal.f_break_sigma_n
