"""A slope walk through the simulator and the estimator (thesis §7.5.4): two steps of the
reference gait placed on a 7 deg plane with a level chassis, simulated (the spring-mass truth
on the inclined footfalls; the IMU carries gravity in the tilted frame, so a level chassis
reads level), written to MCAP, ingested and estimated with ``ground="slope"`` (the IMU gives the
tilt where the coplanar support is inclined). The estimate is held against the truth."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.estimate import estimate
from pipeline.gait import plan_reference_gait
from pipeline.gait.slope import Slope, place_on_slope
from pipeline.ingest import ingest
from pipeline.logio import write_log
from pipeline.robot.model import default_robot
from pipeline.simulate import SimulationConfig, first_steps, simulate, true_springs

ANGLE_DEG = 7.0


@pytest.fixture(scope="module")
def walk(tmp_path_factory: pytest.TempPathFactory) -> dict:
    robot = default_robot()
    plan = first_steps(plan_reference_gait(robot, distance_m=1.0), 2)
    sp = place_on_slope(robot, plan, Slope.from_degrees(ANGLE_DEG))
    springs = true_springs(robot.n_legs, np.random.default_rng(2))
    sim = simulate(robot, sp.plan, springs, SimulationConfig(seed=3, joint_rate_hz=20.0))
    path = write_log(sim.streams, Path(tmp_path_factory.mktemp("slope")) / "s.mcap", "mcap")
    tel = ingest(path)
    kw = {"springs": springs, "imu_mounting_rotvec_rad": np.zeros(3)}
    return {"robot": robot, "slope": sp.slope, "sim": sim, "truth": sim.truth.arrays(),
            "est": estimate(tel, robot, ground="slope", **kw),
            "flat": estimate(tel, robot, ground="flat", **kw)}


def test_truth_holds_the_robot_on_the_slope(walk: dict) -> None:
    robot, slope, tr = walk["robot"], walk["slope"], walk["truth"]
    f = tr["forces"]
    np.testing.assert_allclose(f.sum(axis=1), np.tile([0, 0, robot.weight_n], (len(f), 1)),
                               atol=1e-6 * robot.weight_n)
    # in the slope's frame the feet push up the slope by W sin A and into it by W cos A
    f_slope = f.sum(axis=1) @ slope.rotation()
    a = math.radians(ANGLE_DEG)
    np.testing.assert_allclose(f_slope[:, 0], robot.weight_n * math.sin(a), rtol=1e-9)
    np.testing.assert_allclose(f_slope[:, 2], robot.weight_n * math.cos(a), rtol=1e-9)
    # a level chassis on the slope: the truth attitude is level but for the sag (< 1 deg)
    tilt = Rotation.from_quat(tr["base_pose"][:, 3:]).apply([0, 0, 1.0])
    assert np.degrees(np.arccos(tilt[:, 2])).max() < 1.0


def test_estimate_on_the_slope_recovers_forces_and_ratios(walk: dict) -> None:
    robot, tr, est, flat = walk["robot"], walk["truth"], walk["est"], walk["flat"]
    w6 = robot.weight_n / robot.n_legs
    assert est.valid.all() and est.attitude_from_imu.mean() > 0.9
    assert any("inclined" in w for w in est.warnings)
    err = np.abs(est.forces - tr["forces"]).max(axis=(1, 2)) / w6
    ratio = np.abs(est.tau_ratio - tr["tau_ratio"]).max(axis=1)
    assert np.median(err) < 0.005 and err.max() < 0.02  # measured 0.31 %, max 1.1 % of W/6
    assert np.median(ratio) < 0.01 and ratio.max() < 0.03  # measured 0.55, max 2.4 points
    # the flat-ground support plane (the slope taken as level) is off by ~20 % of W/6
    flat_err = np.abs(flat.forces - tr["forces"]).max(axis=(1, 2)) / w6
    assert flat_err.max() > 0.1


def test_cli_simulate_on_a_slope(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from pipeline.cli.main import main
    from pipeline.simulate import read_truth

    log = tmp_path / "s.mcap"
    assert main(["simulate", "-o", str(log), "--steps", "1", "--slope-deg", "7"]) == 0
    truth, _ = read_truth(tmp_path / "s.truth.npz")
    c = truth.arrays()["forces"].sum(axis=1) @ Slope.from_degrees(7.0).rotation()
    assert np.allclose(c[:, 0] / c[:, 2], math.tan(math.radians(7.0)), rtol=1e-9)
    capsys.readouterr()
    bad = tmp_path / "b.mcap"
    assert main(["simulate", "-o", str(bad), "--steps", "30", "--slope-deg", "14"]) != 0
    err = [e for e in capsys.readouterr().err.strip().splitlines() if "error" in e]
    assert len(err) == 1 and "cannot reach" in err[0] and not bad.exists()
    assert not list(tmp_path.glob("b.*"))
