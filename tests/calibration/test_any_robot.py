"""Calibration of robots other than ATHLETE on their simulated calibration routine (the
shipped quadruped, ANYmal C): IMU-only mode when there is no rig recovers every k_zz within
2 % of the truth, laser mode with a rig file of one corner per leg likewise; a rig of another
corner count is refused naming the file; the springs file carries L legs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from calibration import calibrate, load_rig, write_springs
from calibration.errors import CalibrationModeError, RigFileError
from calibration.stance import planted_feet
from pipeline.fileio.errors import SpringsFileError
from pipeline.fileio.springs_file import read_springs_file
from tests.simulate._any_robot import Run, calibration_run, rig_text

ROBOTS = ("quadruped", "anymal")
TARGET = 0.02
"""The issue's acceptance: IMU-only calibration within 2 % of the true k_zz."""


@pytest.fixture(scope="module", params=ROBOTS)
def run(request: pytest.FixtureRequest) -> Run:
    return calibration_run(request.param)


def _errors(run: Run, k_zz: np.ndarray) -> np.ndarray:
    return k_zz / run.springs.k_zz_n_per_m - 1.0


def test_imu_only_without_a_rig_within_two_percent(run: Run) -> None:
    cal = calibrate(run.tel, run.robot)
    err = _errors(run, cal.springs.k_zz_n_per_m)
    # measured: quadruped -0.17 +1.39 -0.58 +0.35 % (sigmas 0.6-0.9 %), ANYmal C -0.31 +1.58
    # -0.74 +0.53 % (sigmas 0.7-1.0 %)
    assert cal.mode == "imu" and cal.identifiable
    assert np.abs(err).max() < TARGET, np.round(100 * err, 2)
    assert any("no rig file" in w for w in cal.warnings)  # its lasers are said to be unused
    # the truth lies within 3 sigma, and the IMU mounting holds the IMU link's rotation
    assert np.all(np.abs(cal.springs.k_zz_n_per_m - run.springs.k_zz_n_per_m)
                  < 3 * cal.k_zz_sigma_n_per_m * max(cal.sigma_scale, 1.0))
    yaw = 0.5 * np.pi if run.robot.name.startswith("ANYmal C") else 0.0
    assert cal.imu_mount_rad is not None
    np.testing.assert_allclose(cal.imu_mount_rad, [0.0, 0.0, yaw], atol=2e-3)


def test_laser_mode_with_a_rig_of_one_corner_per_leg(run: Run, tmp_path: Path) -> None:
    path = tmp_path / "rig.toml"
    path.write_text(rig_text(run.corners_base_m))
    cal = calibrate(run.tel, run.robot, rig=load_rig(path, run.robot))
    err = _errors(run, cal.springs.k_zz_n_per_m)
    # measured: quadruped -0.75 +0.21 -0.09 +0.39 %, ANYmal C -0.43 +0.17 -0.30 +0.28 %
    assert cal.mode == "laser" and cal.identifiable
    assert np.abs(err).max() < TARGET, np.round(100 * err, 2)
    # the fitted springs file holds the robot's four legs and reads back as fitted
    springs_path = write_springs(cal, tmp_path / "springs.toml")
    back = read_springs_file(springs_path, run.robot.n_legs)
    np.testing.assert_allclose(back.springs.k_zz_n_per_m, cal.springs.k_zz_n_per_m, rtol=1e-12)
    with pytest.raises(SpringsFileError, match="leg5"):
        read_springs_file(springs_path, 6)


def test_a_rig_of_another_corner_count_is_one_line_naming_the_file(run: Run,
                                                                  tmp_path: Path) -> None:
    path = tmp_path / "hexagon_rig.toml"
    six = np.vstack([run.corners_base_m, run.corners_base_m[:2] * 0.5])
    path.write_text(rig_text(six))
    with pytest.raises(RigFileError) as info:
        load_rig(path, run.robot)
    message = str(info.value)
    assert str(path) in message and "names 6 corners" in message and "4 legs" in message
    assert "\n" not in message


def test_laser_mode_without_a_rig_says_what_to_give(run: Run) -> None:
    with pytest.raises(CalibrationModeError, match="--rig"):
        calibrate(run.tel, run.robot, mode="laser")


@pytest.mark.parametrize("lifted", [0, 1, 2, 3])
def test_a_lifted_foot_on_four_is_told_from_its_diagonal_opposite(lifted: int) -> None:
    """On a rectangle of four feet a lifted foot and its diagonal opposite are equally far
    from the plane fitted through all four (on opposite sides); the planted feet are found
    against the plane of the others."""
    feet = np.array([[0.36, 0.22, 0.0], [0.36, -0.22, 0.0], [-0.36, 0.22, 0.0],
                     [-0.36, -0.22, 0.0]])
    tilt = Rotation.from_rotvec([0.02, -0.01, 0.3])  # any attitude of {R}
    up = feet.copy()
    up[lifted, 2] = 0.05
    planted, normal = planted_feet(tilt.apply(np.stack([feet, up])))
    assert planted[0].all()
    assert planted[1].tolist() == [i != lifted for i in range(4)]
    np.testing.assert_allclose(normal[1], tilt.apply([0.0, 0.0, 1.0]), atol=1e-12)
