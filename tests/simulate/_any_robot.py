"""Simulated runs of robots other than ATHLETE, made once per test session and shared by
tests/simulate, tests/calibration and tests/estimate: the shipped quadruped and ANYmal C
(example-robot-data; skipped without it), the calibration routine from the stand with a rig
of four laser corners, and the first steps of their crawl (reference) and sway gaits."""

from __future__ import annotations

import functools
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.ingest import Telemetry, ingest
from pipeline.logio import write_log
from pipeline.robot.model import Robot, load_robot, load_robot_file
from pipeline.simulate import SimulationConfig, build_plan, simulate, true_springs
from pipeline.simulate.run import Simulation
from pipeline.simulate.stand_routine import stand_calibration_plan
from pipeline.statics.springs import Springs
from tests.simulate._anymal import FOOT_K_ZZ_N_M, anymal_robot

QUADRUPED_FILE = Path(__file__).resolve().parents[2] / "pipeline" / "robot" / "data" / \
    "quadruped.toml"
TEST_QUADRUPED = Path(__file__).resolve().parents[1] / "robot" / "data" / "quadruped.toml"


@dataclass(frozen=True, eq=False)
class Run:
    """A simulated calibration run: robot, simulation (truth inside), the ingested log,
    the true springs and the rig's corners (4, 3) m in {R} (where its lasers were)."""

    robot: Robot
    sim: Simulation
    tel: Telemetry
    springs: Springs
    corners_base_m: np.ndarray


def robot_named(which: str) -> Robot:
    """``quadruped`` (shipped), ``anymal`` (ANYmal C; skips without the package) or
    ``test_quadruped`` (tests/robot/data: 2 cm spherical feet, legs lf rf rh lh, no IMU
    link)."""
    if which == "anymal":
        return anymal_robot()
    if which == "test_quadruped":
        return load_robot(TEST_QUADRUPED.with_suffix(".urdf"), TEST_QUADRUPED)
    return load_robot_file(QUADRUPED_FILE)


def rig_corners(robot: Robot) -> np.ndarray:
    """(L, 3) a rig of one laser per leg: the chassis corners above the feet of the stand,
    10 % further out than the hips, 5 cm below the base origin (in {R}, m)."""
    hips = np.array(robot.placement_pos_m[:, 0], dtype=float)
    return np.c_[hips[:, :2] * 1.1, np.full(len(hips), -0.05)]


def rig_text(corners: np.ndarray) -> str:
    """The rig TOML of ``corners`` (L, 3)."""
    lines = ["[corners]"] + [f"corner_{k + 1} = {c.tolist()}" for k, c in enumerate(corners)]
    return "\n".join(lines) + "\n"


def _springs(robot: Robot) -> Springs:
    """True springs around the robot file's k_zz (ANYmal C's file has none: FOOT_K_ZZ_N_M)."""
    return true_springs(robot.n_legs, np.random.default_rng(9),
                        nominal_k_n_per_m=robot.default_k_zz_n_m or FOOT_K_ZZ_N_M)


@functools.cache
def calibration_run(which: str) -> Run:
    """The robot's calibration routine from its stand, default sensors, seed 4."""
    robot = robot_named(which)
    springs = _springs(robot)
    corners = rig_corners(robot)
    sim = simulate(robot, stand_calibration_plan(robot), springs, SimulationConfig(seed=4),
                   corners_base_m=corners)
    return _logged(robot, sim, springs, corners)


@functools.cache
def walk_run(which: str, gait: str = "reference", n_steps: int = 4) -> Run:
    """The first ``n_steps`` of the robot's crawl (``reference``) or ``sway`` gait from its
    stand (:func:`pipeline.simulate.build_plan`), default sensors, seed 4."""
    robot = robot_named(which)
    springs = _springs(robot)
    plan = build_plan(robot, gait, n_steps=n_steps, springs=springs)
    sim = simulate(robot, plan, springs, SimulationConfig(seed=4))
    return _logged(robot, sim, springs, rig_corners(robot))


def _logged(robot: Robot, sim: Simulation, springs: Springs, corners: np.ndarray) -> Run:
    """The run with its log written as MCAP and ingested back."""
    tmp = Path(tempfile.mkdtemp(prefix="swaylab-test-"))
    try:
        tel = ingest(write_log(sim.streams, tmp / "cal.mcap", "mcap"),
                     joint_names=robot.joint_names)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return Run(robot, sim, tel, springs, corners)
