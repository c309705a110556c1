"""``swaylab simulate --robot`` and ``swaylab calibrate --robot`` on the shipped quadruped:
the calibration routine from its stand as a log with its truth, calibrated in IMU-only mode
(it has no rig file) within 2 % of the true springs and written for its four legs; a rig of
another corner count is one line naming the file, with nothing written."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pipeline.cli.main import main
from pipeline.fileio.springs_file import read_springs_file
from pipeline.simulate.truth import read_truth
from tests.simulate._any_robot import QUADRUPED_FILE, rig_text


@pytest.fixture(scope="module")
def simulated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    log = tmp_path_factory.mktemp("quad") / "quad_cal.mcap"
    assert main(["simulate", "--robot", str(QUADRUPED_FILE), "--gait", "calibration",
                 "--seed", "3", "-o", str(log)]) == 0
    return log


def test_simulate_writes_the_quadrupeds_log_and_truth(simulated: Path) -> None:
    truth, meta = read_truth(simulated)
    assert truth.q.shape[1] == 12 and truth.forces.shape[1:] == (4, 3)
    assert meta["robot_identity"]["n_legs"] == 4 and meta["gait"] == "calibration"
    assert meta["joint_names"][:3] == ["LF_HAA", "LF_HFE", "LF_KFE"]
    assert len(meta["springs"]["k_zz"]) == 4
    k = np.asarray(meta["springs"]["k_zz"])  # drawn around the robot file's k_zz
    assert np.all(np.abs(k / 5e4 - 1) <= 0.25)
    lifts = [m["leg"] for m in meta["moves"] if m["kind"] == "lift"]
    assert lifts == [1, 2, 3, 4]


def test_calibrate_imu_only_within_two_percent(simulated: Path, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "springs.toml"
    assert main(["calibrate", str(simulated), "--robot", str(QUADRUPED_FILE),
                 "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "IMU-only mode" in printed
    fitted = read_springs_file(out, 4)
    assert fitted.fit["mode"] == "imu"
    _truth, meta = read_truth(simulated)
    err = fitted.springs.k_zz_n_per_m / np.asarray(meta["springs"]["k_zz"]) - 1
    assert np.abs(err).max() < 0.02, np.round(100 * err, 2)
    assert json.loads(json.dumps(fitted.fit))  # the [fit] table reads back


def test_a_six_corner_rig_for_four_legs_is_refused(simulated: Path, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    rig = tmp_path / "rig.toml"
    rig.write_text(rig_text(np.tile([0.3, 0.2, -0.05], (6, 1))))
    out = tmp_path / "springs.toml"
    rc = main(["calibrate", str(simulated), "--robot", str(QUADRUPED_FILE), "--rig", str(rig),
               "-o", str(out)])
    lines = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and len(lines) == 1
    assert str(rig) in lines[0] and "names 6 corners" in lines[0] and "4 legs" in lines[0]
    assert not out.exists()
