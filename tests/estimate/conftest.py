"""Logs for the estimate tests, each estimated once per session.

Besides the shipped sample logs, logs made other ways than the default simulator run, through
the library (gait planner, simulator, log writer, ingest): another payload, rates, move
timing, noise, bias and IMU clock; another standing height, heading, Tweel springs and no
holds between moves; no IMU at all. The estimator never sees a plan or a truth: the tests
hold its output against the truth the simulator kept.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pipeline.estimate import Estimate, estimate
from pipeline.fileio.springs_file import springs_from_json
from pipeline.gait import plan_reference_gait
from pipeline.ingest import Telemetry, ingest
from pipeline.logio import write_log
from pipeline.robot.model import Robot, default_robot
from pipeline.robot.poses import driving_pose
from pipeline.simulate import SimulationConfig, first_steps, read_truth, simulate, true_springs
from pipeline.statics.springs import Springs

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"


@dataclass(frozen=True)
class Case:
    """One estimated log with its truth: est, tel, truth arrays (dict), moves (truth JSON
    list), bias (J,) injected torque bias, robot (with payload), springs (true)."""

    name: str
    est: Estimate
    tel: Telemetry
    truth: dict[str, np.ndarray]
    moves: list[dict[str, Any]]
    bias: np.ndarray
    robot: Robot
    springs: Springs


def _sample_case(name: str, log: str) -> Case:
    truth, meta = read_truth(SAMPLES / f"{name}.truth.npz")
    robot = default_robot(payload_kg=float(meta["payload_kg"]))
    springs = springs_from_json(meta["springs"], robot.n_legs)
    tel = ingest(SAMPLES / log)
    est = estimate(tel, robot, springs=springs)
    return Case(name, est, tel, truth.arrays(), meta["moves"],
                np.asarray(meta["torque_bias_nm"]), robot, springs)


def simulated_case(tmp: Path, name: str, robot: Robot, plan: Any, springs: Springs,
                   cfg: SimulationConfig, *, fmt: str = "mcap", drop_imu: bool = False,
                   payload_given: bool = True, streams_hook: Any = None) -> Case:
    """Simulate, write the log, ingest it, estimate it (with the true springs/payload)."""
    sim = simulate(robot, plan, springs, cfg)
    streams = sim.streams
    if drop_imu:
        streams = replace(streams, imu=None)
    if streams_hook is not None:
        streams = streams_hook(streams)
    suffix = {"ros1": ".bag", "ros2": ""}.get(fmt, ".mcap")
    path = write_log(streams, tmp / f"{name}{suffix}", fmt)
    tel = ingest(path)
    base = default_robot()
    off_centre = not np.allclose(robot.payload_com_base_m, robot.base_com_m)
    est = estimate(tel, base, springs=springs,
                   payload_kg=robot.payload_kg if payload_given else 0.0,
                   payload_xyz_m=robot.payload_com_base_m if off_centre else None)
    return Case(name, est, tel, sim.truth.arrays(), sim.meta["moves"], sim.torque_bias_nm,
                robot, springs)


@pytest.fixture(scope="session")
def sample_reference() -> Case:
    return _sample_case("walk_reference", "walk_reference.mcap")


@pytest.fixture(scope="session")
def sample_sway() -> Case:
    return _sample_case("walk_sway", "walk_sway.mcap")


@pytest.fixture(scope="session")
def sample_ros1() -> Case:
    return _sample_case("walk_reference_ros1", "walk_reference_ros1.bag")


@pytest.fixture(scope="session")
def sample_ros2() -> Case:
    return _sample_case("walk_reference_ros2", "walk_reference_ros2")


@pytest.fixture(scope="session")
def sample_calibration() -> Case:
    """Poses at 1.85 / 2.0 / 2.15 m, the body shifted, rolled and pitched 3 deg, single-leg
    lifts set down in place (no swing), Range topics with six sensors sharing each stamp."""
    return _sample_case("calibration", "calibration.mcap")


@pytest.fixture(scope="session")
def logs_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("estimate_logs")


@pytest.fixture(scope="session")
def payload_fast(logs_dir: Path) -> Case:
    """250 kg payload, 100 Hz joints / 200 Hz IMU, quick moves with short holds, noisier
    encoders, other bias, IMU clock 50 ms ahead at +120 ppm, ROS 1 bag, three steps."""
    robot = default_robot(payload_kg=250.0)
    plan = first_steps(plan_reference_gait(robot), 3)
    springs = true_springs(robot.n_legs, np.random.default_rng(41))
    cfg = SimulationConfig(seed=21, joint_rate_hz=100.0, imu_rate_hz=200.0, lift_s=0.7,
                           swing_s=1.0, plant_s=0.7, shift_s=1.3, hold_s=0.25,
                           initial_hold_s=1.5, final_hold_s=1.5, encoder_noise_deg=0.015,
                           torque_bias_frac=0.06, torque_noise_frac=0.006, imu_offset_s=0.05,
                           imu_skew_ppm=120.0, yaw_drift_deg_s=-0.01, imu_noise_deg=0.08,
                           joint_jitter_s=1e-4, imu_jitter_s=5e-5)
    return simulated_case(logs_dir, "payload_fast", robot, plan, springs, cfg, fmt="ros1")


@pytest.fixture(scope="session")
def low_tweel(logs_dir: Path) -> Case:
    """Another standing pose (1.85 m, feet at 1.5 m), heading 30 deg, shorter steps and a
    lower lift, two-stage Tweel springs, 40 Hz joints, no holds between moves, two steps."""
    robot = default_robot()
    start = driving_pose(robot, height_m=1.85, foot_radius_m=1.5)
    plan = first_steps(plan_reference_gait(robot, heading_rad=np.radians(30.0),
                                           step_length_m=0.3, lift_height_m=0.10,
                                           start=start), 2)
    springs = Springs.tweel(robot.n_legs)
    cfg = SimulationConfig(seed=33, joint_rate_hz=40.0, hold_s=0.0, initial_hold_s=2.0,
                           final_hold_s=2.0, lift_s=1.2, swing_s=1.8, plant_s=1.2,
                           shift_s=2.5, torque_bias_frac=0.12)
    return simulated_case(logs_dir, "low_tweel", robot, plan, springs, cfg)


@pytest.fixture(scope="session")
def payload_off_centre(logs_dir: Path) -> Case:
    """180 kg carried 0.35 m towards face 1, 0.2 m to the side, 0.1 m below the hip plane,
    one sway-free reference step, ROS 2 bag directory."""
    xyz = np.array([0.35, -0.2, -0.1])
    robot = default_robot().with_payload(180.0, xyz)
    plan = first_steps(plan_reference_gait(robot), 2)
    springs = true_springs(robot.n_legs, np.random.default_rng(77))
    return simulated_case(logs_dir, "payload_off_centre", robot, plan, springs,
                          SimulationConfig(seed=44, joint_rate_hz=60.0), fmt="ros2")


@pytest.fixture(scope="session")
def no_imu(logs_dir: Path) -> Case:
    """Two reference steps without any IMU topic (kinematics only)."""
    robot = default_robot()
    plan = first_steps(plan_reference_gait(robot), 2)
    springs = true_springs(robot.n_legs, np.random.default_rng(5))
    return simulated_case(logs_dir, "no_imu", robot, plan, springs, SimulationConfig(seed=8),
                          drop_imu=True)
