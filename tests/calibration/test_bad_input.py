"""Bad input gives a typed error or a flagged result naming what is wrong, never a silent fit:
no holds, feet never unloaded, a five-corner rig, readings outside their range, no sensors for
the mode, a fit that does not converge."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from calibration import calibrate, load_rig
from calibration.api import observations
from calibration.errors import CalibrationModeError, NoHoldsError, RigFileError, UnidentifiedError
from calibration.fit import fit
from calibration.holds import average_holds
from calibration.model import CalibrationModel
from calibration.params import Layout
from calibration.rig import default_rig
from calibration.stance import stance
from pipeline.ingest.telemetry import RangeSeries, Telemetry
from pipeline.robot.model import Robot
from tests.calibration.conftest import Run


def _before(tel: Telemetry, t_cut: float) -> Telemetry:
    """The telemetry up to ``t_cut`` (s), every stream cut alike."""
    k = tel.t <= t_cut

    def cut(series: dict[int, RangeSeries]) -> dict[int, RangeSeries]:
        return {i: RangeSeries(s.frame_id, s.t[s.t <= t_cut], s.range_m[s.t <= t_cut])
                for i, s in series.items()}

    return dataclasses.replace(
        tel, t=tel.t[k], stamp_ns=tel.stamp_ns[k], q=tel.q[k], qd=tel.qd[k],
        effort=tel.effort[k], imu_quat_xyzw=tel.imu_quat_xyzw[k], gyro=tel.gyro[k],
        accel=tel.accel[k], corner_heights=cut(tel.corner_heights),
        tire_compressions=cut(tel.tire_compressions))


def test_a_log_that_never_holds_still(athlete: Robot, sample_run: Run) -> None:
    tel = sample_run.telemetry
    drifting = dataclasses.replace(tel, q=tel.q + 0.02 * (tel.t - tel.t[0])[:, None])
    with pytest.raises(NoHoldsError, match="no still hold"):
        calibrate(drifting, athlete)


def test_feet_never_unloaded_are_named(athlete: Robot, sample_run: Run) -> None:
    """The run cut after foot 3's lift: feet 4-6 are never lifted."""
    meta = sample_run.path.with_name("calibration.truth.json").read_text()
    moves = json.loads(meta)["moves"]
    t_cut = next(m["t_end"] for m in moves if m["kind"] == "plant" and m["leg"] == 3) + 1.5
    tel = _before(sample_run.telemetry, t_cut)
    try:
        cal = calibrate(tel, athlete, mode="laser")
    except UnidentifiedError as err:
        cal = err.calibration
    assert any(w.startswith("feet 4, 5, 6 never unloaded") for w in cal.warnings)


def test_a_rig_naming_five_corners(athlete: Robot, tmp_path) -> None:
    rig = default_rig(athlete)
    lines = ["[corners]"] + [f"corner_{k} = {rig.corners_base_m[k - 1].tolist()}"
                             for k in range(1, 6)]
    path = tmp_path / "rig.toml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(RigFileError, match=r"names 5 corners .*\(missing corner_6\)"):
        load_rig(path, athlete)


@pytest.mark.parametrize("text, key", [
    ("[lasers]\n", "missing \\[corners\\]"),
    ("[corners]\ncorner_1 = [1, 2]\n", "corner_1 must be three finite numbers"),
    ("[corners]\ncorner_9 = [1, 2, 3]\n", "corner_9: corner numbers run 1..6"),
    ("[corners]\nleft = [1, 2, 3]\n", "'left' is not corner_k"),
    ("corners = [", "not valid TOML"),
])
def test_rig_file_errors_name_the_key(athlete: Robot, tmp_path, text: str, key: str) -> None:
    path = tmp_path / "rig.toml"
    path.write_text(text)
    with pytest.raises(RigFileError, match=key):
        load_rig(path, athlete)


def test_the_rig_file_round_trips_the_default_corners(athlete: Robot, sample_run: Run,
                                                     tmp_path) -> None:
    rig = default_rig(athlete)
    lines = ["[corners]"] + [f"corner_{k} = {rig.corners_base_m[k - 1].tolist()}"
                             for k in (3, 1, 2, 6, 5, 4)]  # any order
    path = tmp_path / "rig.toml"
    path.write_text("\n".join(lines) + "\n[limits]\ncorner_max_m = 4.0\n")
    loaded = load_rig(path, athlete)
    np.testing.assert_array_equal(loaded.corners_base_m, rig.corners_base_m)
    assert loaded.corner_range_m == (0.05, 4.0)
    a = calibrate(sample_run.telemetry, athlete, rig=loaded, mode="laser")
    b = calibrate(sample_run.telemetry, athlete, mode="laser")
    np.testing.assert_array_equal(a.springs.k_zz_n_per_m, b.springs.k_zz_n_per_m)
    # a wrong rig (corners 5 cm further out) fits measurably worse
    moved = dataclasses.replace(rig, corners_base_m=rig.corners_base_m * [1.04, 1.04, 1.0])
    c = calibrate(sample_run.telemetry, athlete, rig=moved, mode="laser")
    assert c.chi2 > 2 * b.chi2


def test_readings_outside_their_range_are_refused_and_named(athlete: Robot,
                                                           sample_run: Run) -> None:
    tel = sample_run.telemetry
    corners = dict(tel.corner_heights)
    broken = corners[2]
    corners[2] = RangeSeries(broken.frame_id, broken.t, np.full(broken.t.size, 9.9))
    glitch = corners[5]
    values = glitch.range_m.copy()
    values[[10, 50, 90]] = -1.0
    corners[5] = RangeSeries(glitch.frame_id, glitch.t, values)
    cal = calibrate(dataclasses.replace(tel, corner_heights=corners), athlete, mode="laser")
    assert any("corner laser 2 is not used" in w for w in cal.warnings)
    assert any(w.startswith("corner laser 5: 3 of") for w in cal.warnings)
    assert not any(r["sensor"] == "corner_2" for r in cal.residuals)
    err = cal.springs.k_zz_n_per_m / sample_run.springs.k_zz_n_per_m - 1
    assert np.abs(err).max() < 0.015


def test_modes_need_their_sensors(athlete: Robot, sample_run: Run) -> None:
    tel = sample_run.telemetry
    no_lasers = dataclasses.replace(tel, corner_heights={}, tire_compressions={})
    with pytest.raises(CalibrationModeError, match="--mode laser needs"):
        calibrate(no_lasers, athlete, mode="laser")
    assert calibrate(no_lasers, athlete).mode == "imu"
    blind = dataclasses.replace(no_lasers, imu_quat_xyzw=np.full_like(tel.imu_quat_xyzw, np.nan))
    with pytest.raises(CalibrationModeError, match="neither calibration lasers nor IMU"):
        calibrate(blind, athlete)


def test_a_fit_stopped_early_is_flagged_not_converged(athlete: Robot,
                                                      sample_run: Run) -> None:
    rig = default_rig(athlete)
    hd = average_holds(sample_run.telemetry, rig)
    obs = observations(hd, 6, "laser", rig.tire_ids, [])
    model = CalibrationModel(stance(athlete, hd.q_rad), athlete.weight_n, rig.corners_base_m,
                             Layout(6))
    res = fit(model, obs, np.full(6, np.log(20000.0)), max_nfev=1)
    assert not res.converged
    assert fit(model, obs, np.full(6, np.log(20000.0))).converged
