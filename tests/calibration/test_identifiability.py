"""What a run can and cannot identify: symmetric poses only give the mean stiffness (and
two tilt combinations), never per-foot values; the result says so and refuses to be used."""

from __future__ import annotations

import numpy as np
import pytest

from calibration import UnidentifiedError, calibrate, write_springs
from pipeline.robot.model import Robot
from tests.calibration.conftest import Run


def test_symmetric_poses_identify_only_the_mean(athlete: Robot, symmetric_run: Run) -> None:
    with pytest.raises(UnidentifiedError) as info:
        calibrate(symmetric_run.telemetry, athlete, mode="laser")
    assert "mean k_zz" in str(info.value) and "--allow-unidentified" in str(info.value)
    cal = info.value.calibration
    assert cal is not None and not cal.identifiable
    assert cal.rank == 3 < len(cal.parameter_names)  # mean sag, roll, pitch
    assert any("never unloaded" in w for w in cal.warnings)
    # the identified combination is right: the mean of ln k_zz (a geometric mean) ...
    true_mean = np.exp(np.mean(np.log(symmetric_run.springs.k_zz_n_per_m)))
    fit_mean = np.exp(np.mean(np.log(cal.springs.k_zz_n_per_m)))
    assert abs(fit_mean / true_mean - 1) < 0.01
    # ... while the per-foot values carry sigmas that say they are not known
    assert np.all(cal.k_zz_sigma_n_per_m / cal.springs.k_zz_n_per_m > 0.10)


def test_allow_unidentified_returns_the_flagged_result(athlete: Robot, symmetric_run: Run,
                                                       tmp_path) -> None:
    cal = calibrate(symmetric_run.telemetry, athlete, mode="laser", allow_unidentified=True)
    assert not cal.identifiable and cal.unidentified
    with pytest.raises(UnidentifiedError):
        write_springs(cal, tmp_path / "springs.toml")
    assert not (tmp_path / "springs.toml").exists()
    write_springs(cal, tmp_path / "springs.toml", allow_unidentified=True)
    assert "identifiable = false" in (tmp_path / "springs.toml").read_text()


def test_imu_symmetric_poses_do_not_even_give_the_mean(athlete: Robot,
                                                       symmetric_run: Run) -> None:
    """Level poses do not tilt the body: the IMU sees no stiffness at all."""
    with pytest.raises(UnidentifiedError) as info:
        calibrate(symmetric_run.telemetry, athlete, mode="imu")
    assert "mean k_zz" not in str(info.value)
    assert info.value.calibration.rank <= 3


def test_a_full_run_is_identified_with_correlations_below_one(athlete: Robot,
                                                              sample_run: Run) -> None:
    cal = calibrate(sample_run.telemetry, athlete, mode="imu")
    assert cal.identifiable and cal.rank == len(cal.parameter_names) == 9
    off = cal.correlation - np.diag(np.diag(cal.correlation))
    assert np.abs(off).max() < 0.99
    assert np.isfinite(cal.condition_number) and cal.condition_number > 1
