"""The estimate's ground model through the CLI (``swaylab estimate --ground``): a 7 deg slope
walk simulated by ``swaylab simulate --slope-deg 7`` (2 steps, a level chassis: the IMU reads
level, the planted feet's plane is inclined in {R}) and estimated with the true springs and the
IMU's mounting given. With ``--ground slope`` (and ``auto``, the default, which reads the slope
from the log) the forces and torque ratios are held against the truth sidecar, and the
walk's terrain against the simulated slope; with ``--ground flat`` they are worse. Bad
ground options are one line."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pipeline.cli.main import main
from pipeline.robot.model import default_robot

SLOPE_DEG = 7.0
HEADING_DEG = 30.0


@pytest.fixture(scope="module")
def slope_walk(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    from pipeline.simulate import read_truth

    tmp = Path(tmp_path_factory.mktemp("ground"))
    log = tmp / "slope.mcap"
    assert main(["simulate", "-o", str(log), "--steps", "2", "--slope-deg", str(SLOPE_DEG),
                 "--slope-heading-deg", str(HEADING_DEG), "--joint-rate-hz", "20",
                 "--imu-rate-hz", "20"]) == 0
    truth, _ = read_truth(tmp / "slope.truth.npz")
    out: dict[str, Any] = {"truth": truth.arrays()}
    for ground in ("slope", "flat", "auto"):
        d = tmp / ground
        args = ["estimate", str(log), "-o", str(d), "--springs", str(tmp / "slope.truth.json"),
                "--imu-mounting-deg", "0,0,0"]
        assert main(args + ([] if ground == "auto" else ["--ground", ground])) == 0
        with np.load(d / "estimate.npz") as z:
            out[ground] = {"forces": z["forces"], "tau_ratio": z["tau_ratio"],
                           "valid": z["valid"]}
        out[ground]["json"] = json.loads((d / "estimate.json").read_text(encoding="utf-8"))
    return out


def _errors(est: dict[str, Any], truth: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """Per sample the largest force error (fraction of W/6) and torque-ratio error."""
    w6 = default_robot().weight_n / 6
    f = np.abs(est["forces"] - truth["forces"]).max(axis=(1, 2)) / w6
    r = np.abs(est["tau_ratio"] - truth["tau_ratio"]).max(axis=1)
    return f, r


def test_slope_ground_recovers_the_truth_and_flat_does_not(slope_walk: dict[str, Any]) -> None:
    truth = slope_walk["truth"]
    f, r = _errors(slope_walk["slope"], truth)
    assert slope_walk["slope"]["valid"].all()
    assert np.median(f) < 0.005 and np.median(r) < 0.01  # 0.31 % of W/6, 0.55 points
    f_flat, r_flat = _errors(slope_walk["flat"], truth)
    assert np.median(f_flat) > 5 * np.median(f) and np.median(r_flat) > 5 * np.median(r)
    # auto reads the slope from the log: the same numbers as --ground slope
    f_auto, r_auto = _errors(slope_walk["auto"], truth)
    np.testing.assert_allclose(f_auto, f, atol=1e-9)
    np.testing.assert_allclose(r_auto, r, atol=1e-9)


def test_terrain_gives_the_slope_and_its_heading(slope_walk: dict[str, Any]) -> None:
    for ground in ("slope", "auto"):
        ter = slope_walk[ground]["json"]["segments"][0]["terrain"]
        assert ter["ground"] == "slope" and ter["ground_option"] == ground
        assert abs(math.degrees(ter["slope_rad"]) - SLOPE_DEG) < 0.5
        assert abs(math.degrees(ter["uphill_heading_rad"]) - HEADING_DEG) < 2.0
        assert ter["uneven_samples"] == 0  # a plane: the planted feet stay coplanar
    flat = slope_walk["flat"]["json"]["segments"][0]["terrain"]
    assert flat["ground"] == "flat" and flat["uphill_heading_rad"] is None
    # what auto saw: the IMU tilted by the slope on every coplanar stance
    auto = slope_walk["auto"]["json"]["segments"][0]["terrain"]
    assert auto["tilted_fraction"] > 0.95
    assert abs(math.degrees(auto["imu_tilt_rad"]) - SLOPE_DEG) < 0.5


def test_bad_ground_option_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from pipeline.estimate import estimate
    from pipeline.estimate.errors import EstimateOptionError
    from pipeline.estimate.windowed import estimate_log

    log = tmp_path / "none.mcap"
    log.write_bytes(b"")
    for cmd in (["estimate", str(log), "-o", str(tmp_path / "o")], ["run", "-o",
                str(tmp_path / "r"), "--reference", str(log)]):
        assert main([*cmd, "--ground", "sideways"]) != 0
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "--ground" in err[0] and "'flat'" in err[0]
        assert not (tmp_path / "o").exists() and not (tmp_path / "r").exists()
    with pytest.raises(EstimateOptionError, match="ground 'hill'"):
        estimate_log(log, default_robot(), ground="hill")
    with pytest.raises(EstimateOptionError, match="flat, slope, auto"):
        estimate(None, default_robot(), ground="hill")  # type: ignore[arg-type]
