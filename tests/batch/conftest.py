"""Fixtures of the batch tests: short simulated walks in other formats and rates than the
sample logs, and one local Dask cluster (two worker processes) shared by the tests."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from distributed import Client

from pipeline.batch import dask_client
from pipeline.fileio.springs_file import read_springs_file
from pipeline.robot.model import default_robot
from pipeline.simulate import (
    SimulationConfig,
    build_plan,
    simulate,
    true_springs,
    write_simulation,
)

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"


@pytest.fixture(scope="session")
def sim_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two 2-step reference walks: a ROS 1 bag at 100 Hz joint states / 200 Hz IMU on the tires
    of ``sample_logs/calibration.mcap`` (so that a fit to it applies), and a ROS 2 bag directory
    at 50 Hz with other tires, seed and latency; truth sidecars beside them."""
    out = tmp_path_factory.mktemp("sim")
    robot = default_robot()
    plan = build_plan(robot, "reference", n_steps=2)
    for name, fmt, seed, cfg in (
            ("walk100.bag", "ros1", 5, {"joint_rate_hz": 100.0, "imu_rate_hz": 200.0}),
            ("walk_ros2", "ros2", 6, {"latency_s": 0.02})):
        springs = (read_springs_file(SAMPLES / "calibration.truth.json", robot.n_legs).springs
                   if seed == 5 else true_springs(robot.n_legs, np.random.default_rng(seed)))
        sim = simulate(robot, plan, springs, SimulationConfig(seed=seed, **cfg))
        write_simulation(sim, out / name, fmt)
    return out


@pytest.fixture(scope="session")
def local_client() -> Iterator[Client]:
    """A local cluster of two single-threaded worker processes."""
    with dask_client(None, 2) as client:
        yield client


def broken_log(path: Path) -> Path:
    """A file with MCAP magic and nothing readable after it."""
    path.write_bytes(b"\x89MCAP0\r\n" + b"\x01" + bytes(range(256)) * 4)
    return path
