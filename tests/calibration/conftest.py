"""Fixtures of the calibration tests: the shipped calibration log and simulated runs the
calibration was not designed around, written as real MCAP logs and ingested back."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from pipeline.ingest import ingest
from pipeline.ingest.telemetry import Telemetry
from pipeline.robot.model import Robot
from pipeline.simulate.calibration_routine import calibration_plan
from pipeline.simulate.config import SimulationConfig
from pipeline.simulate.output import write_simulation
from pipeline.simulate.run import simulate
from pipeline.simulate.springs_truth import true_springs
from pipeline.statics.springs import Springs

SAMPLE = Path(__file__).resolve().parents[2] / "sample_logs" / "calibration.mcap"


@dataclass(frozen=True)
class Run:
    """A calibration log on disk, its telemetry and its true springs (from the sidecar)."""

    path: Path
    telemetry: Telemetry
    springs: Springs
    payload_kg: float


def _truth_springs(path: Path) -> Springs:
    side = json.loads(path.with_name(path.stem + ".truth.json").read_text())["springs"]
    return Springs.create(6, side["k_xx"], side["k_yy"], side["k_zz"])


@pytest.fixture(scope="session")
def sample_run() -> Run:
    return Run(SAMPLE, ingest(SAMPLE), _truth_springs(SAMPLE), 0.0)


def _simulated(tmp: Path, name: str, robot: Robot, plan_kwargs: dict[str, object],
               cfg: SimulationConfig, seed: int) -> Run:
    plan = calibration_plan(robot, **plan_kwargs)  # type: ignore[arg-type]
    springs = true_springs(robot.n_legs, np.random.default_rng([seed, 11]))
    sim = simulate(robot, plan, springs, cfg)
    path = tmp / f"{name}.mcap"
    write_simulation(sim, path, "mcap")
    return Run(path, ingest(path), _truth_springs(path), robot.payload_kg)


@pytest.fixture(scope="session")
def other_run(athlete: Robot, tmp_path_factory: pytest.TempPathFactory) -> Run:
    """Not our routine's numbers: 150 kg payload, hips at 1.9 m on a 1.5 m footprint, other
    shifts and tilts, feet lifted in another order, 1.6 s holds, 3 Hz laser rounds whose six
    readings share one header stamp, an IMU mounted 0.4/-0.3/2 deg off the body axes."""
    cfg = SimulationConfig(seed=42, calibration_hold_s=1.6, range_rate_hz=3.0,
                           range_shared_stamp=True, imu_mount_roll_deg=0.4,
                           imu_mount_pitch_deg=-0.3, imu_mount_yaw_deg=2.0)
    kwargs = {"height_m": 1.9, "foot_radius_m": 1.5, "shift_m": 0.12, "tilt_deg": 2.5,
              "legs": (3, 1, 5, 2, 6, 4)}
    return _simulated(tmp_path_factory.mktemp("other"), "other", athlete.with_payload(150.0),
                      kwargs, cfg, 42)


@pytest.fixture(scope="session")
def symmetric_run(athlete: Robot, tmp_path_factory: pytest.TempPathFactory) -> Run:
    """Only the symmetric poses (three heights), no lifts: per-foot values unidentifiable."""
    cfg = SimulationConfig(seed=8, calibration_hold_s=1.5)
    return _simulated(tmp_path_factory.mktemp("sym"), "symmetric", athlete,
                      {"asymmetric": False, "legs": ()}, cfg, 8)
