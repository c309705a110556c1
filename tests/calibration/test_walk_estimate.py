"""Calibrated springs make the estimate of a walk of the same robot better than the default
springs do (the shipped walk and calibration share one robot: seed 1). Needs the estimation
stage (``pipeline.estimate.estimate``); skipped where it is absent."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from calibration import calibrate
from pipeline.ingest import ingest
from pipeline.robot.model import Robot
from pipeline.simulate.truth import read_truth
from pipeline.statics.springs import Springs
from tests.calibration.conftest import Run

WALK = Path(__file__).resolve().parents[2] / "sample_logs" / "walk_reference.mcap"


def test_calibrated_springs_improve_the_walk_estimate(athlete: Robot, sample_run: Run) -> None:
    est_mod = pytest.importorskip("pipeline.estimate.api", reason="estimation stage absent")
    tel = ingest(WALK)
    truth, _ = read_truth(WALK)
    cal = calibrate(sample_run.telemetry, athlete)
    errors = {}
    for name, springs in (("default", Springs.uniform(6)), ("calibrated", cal.springs)):
        est = est_mod.estimate(tel, athlete, springs=springs)
        ok = np.asarray(est.valid, bool)
        assert ok.mean() > 0.9
        errors[name] = (np.sqrt(np.mean((est.forces - truth.forces)[ok] ** 2)),
                        np.sqrt(np.mean((est.tau - truth.tau)[ok] ** 2)),
                        np.sqrt(np.mean((est.base_pose[:, 2] - truth.base_pose[:, 2])[ok] ** 2)))
    force_d, tau_d, z_d = errors["default"]
    force_c, tau_c, z_c = errors["calibrated"]
    assert force_c < force_d / 10 and tau_c < tau_d / 10 and z_c < z_d / 10, errors
    assert force_c < 10.0  # N, against contact forces of ~1500 N
