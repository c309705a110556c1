"""The IMU mounting that calibration's imu mode fits travels in the springs file's ``[imu]``
table (docs/formats.md: unknown keys are ignored by older readers) and is read back exactly."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

from calibration import calibrate
from calibration.output import write_springs
from pipeline.fileio.springs_file import read_springs_file
from pipeline.robot.model import Robot
from tests.calibration.conftest import Run


def test_imu_mode_writes_the_mounting_into_the_springs_file(athlete: Robot, other_run: Run,
                                                             tmp_path: Path) -> None:
    cal = calibrate(other_run.telemetry, athlete, mode="imu", payload_kg=150.0)
    assert cal.imu_mount_rad is not None and cal.imu_mount_sigma_rad is not None
    path = write_springs(cal, tmp_path / "springs.toml")
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    assert set(doc["imu"]) == {"mounting_rotvec_rad", "mounting_sigma_rad"}
    back = read_springs_file(path, athlete.n_legs)
    assert back.imu_mounting_rotvec_rad is not None
    np.testing.assert_allclose(back.imu_mounting_rotvec_rad, cal.imu_mount_rad, rtol=1e-12)
    # the simulated mounting (0.4, -0.3, 2 deg) is inside the fit's stated uncertainty
    assert np.all(np.asarray(doc["imu"]["mounting_sigma_rad"]) < np.radians(0.1))
    np.testing.assert_allclose(np.degrees(back.imu_mounting_rotvec_rad), [0.4, -0.3, 2.0],
                               atol=0.15)


def test_laser_mode_writes_no_imu_table(athlete: Robot, sample_run: Run, tmp_path: Path
                                        ) -> None:
    cal = calibrate(sample_run.telemetry, athlete, mode="laser")
    path = write_springs(cal, tmp_path / "springs.toml")
    assert "imu" not in tomllib.loads(path.read_text(encoding="utf-8"))
    assert read_springs_file(path, athlete.n_legs).imu_mounting_rotvec_rad is None
