"""Recovery of simulated ground truth: the shipped log and a run the code was not designed
around (other height, footprint, tilts, lift order, hold length, laser rate, shared stamps,
payload, a mis-mounted IMU), in laser and IMU-only mode; sigma, bootstrap and hold-out checks."""

from __future__ import annotations

import numpy as np
import pytest

from calibration import calibrate
from calibration.api import observations
from calibration.diagnostics import bootstrap_refits, bootstrap_theta, leave_one_hold_out
from calibration.fit import fit
from calibration.holds import average_holds
from calibration.model import CalibrationModel
from calibration.params import Layout
from calibration.rig import default_rig
from calibration.stance import stance
from pipeline.robot.model import Robot
from tests.calibration.conftest import Run

TARGET = {"laser": 0.015, "imu": 0.02}


def _rel_error(cal, run: Run) -> np.ndarray:
    return cal.springs.k_zz_n_per_m / run.springs.k_zz_n_per_m - 1.0


@pytest.mark.parametrize("mode", ["laser", "imu"])
@pytest.mark.parametrize("which", ["sample_run", "other_run"])
def test_per_foot_k_zz_is_recovered_within_target_and_sigma(
        athlete: Robot, mode: str, which: str, request: pytest.FixtureRequest) -> None:
    run: Run = request.getfixturevalue(which)
    cal = calibrate(run.telemetry, athlete, mode=mode, payload_kg=run.payload_kg)
    err = _rel_error(cal, run)
    assert cal.mode == mode and cal.model == "linear" and cal.converged and cal.identifiable
    assert np.abs(err).max() < TARGET[mode], err
    rel_sigma = cal.k_zz_sigma_n_per_m / cal.springs.k_zz_n_per_m
    assert np.all(rel_sigma < TARGET[mode] / 1.5)  # the run resolves the target
    assert np.all(np.abs(err) < 4.0 * rel_sigma), (err, rel_sigma)  # and sigma is honest
    # the bootstrap over holds agrees with the Jacobian's sigma within a factor of 3 (it is
    # itself uncertain: a foot's information sits in the few holds that unload it)
    ratio = cal.bootstrap_sigma / cal.k_zz_sigma_n_per_m
    assert np.all((ratio > 1 / 3) & (ratio < 3)), ratio
    assert 0.5 < cal.chi2 / cal.dof < 1.6
    assert len(cal.holds) == 28 and cal.tangential == "k_zz"
    kinds = {r["sensor"].split("_")[0] for r in cal.residuals}
    assert kinds == ({"corner", "tire"} if mode == "laser" else {"up"})


def test_imu_mode_recovers_the_imu_mounting(athlete: Robot, other_run: Run) -> None:
    cal = calibrate(other_run.telemetry, athlete, mode="imu", payload_kg=150.0)
    assert cal.imu_mount_rad is not None
    np.testing.assert_allclose(np.rad2deg(cal.imu_mount_rad), [0.4, -0.3, 2.0], atol=0.15)


def test_auto_mode_picks_laser_when_the_log_has_ranges(athlete: Robot, sample_run: Run) -> None:
    cal = calibrate(sample_run.telemetry, athlete)
    assert cal.mode == "laser"
    assert np.abs(cal.correlation.diagonal() - 1).max() < 1e-12
    assert cal.correlation.shape == (6, 6) and cal.parameter_names[0] == "k_zz[leg1]"


def test_the_payload_sets_the_stiffness_scale(athlete: Robot, other_run: Run) -> None:
    """Sag depends on weight / stiffness: the 150 kg run calibrated as if unloaded gives
    springs softer by the weight ratio (which is why --payload matters), still fitting."""
    cal = calibrate(other_run.telemetry, athlete, mode="laser", payload_kg=0.0)
    ratio = athlete.weight_n / athlete.with_payload(150.0).weight_n
    np.testing.assert_allclose(cal.springs.k_zz_n_per_m / other_run.springs.k_zz_n_per_m,
                               ratio, rtol=0.015)


def test_linearised_hold_out_matches_full_refits(athlete: Robot, sample_run: Run) -> None:
    rig = default_rig(athlete)
    hd = average_holds(sample_run.telemetry, rig)
    obs = observations(hd, 6, "laser", rig.tire_ids, [])
    model = CalibrationModel(stance(athlete, hd.q_rad), athlete.weight_n, rig.corners_base_m,
                             Layout(6))
    res = fit(model, obs, np.full(6, np.log(39000.0)))
    rows, _ = np.nonzero(obs.use)
    loho = leave_one_hold_out(res, rows, hd.n_holds)
    for h in (0, 17, 25):  # a symmetric pose, a lift, another lift
        keep = np.flatnonzero(np.arange(hd.n_holds) != h)
        refit = fit(model.subset(keep), obs.subset(keep), res.theta)
        np.testing.assert_allclose(res.theta + loho.delta[h], refit.theta, atol=0.05 * np.max(
            refit.sigma))
        pred = model.predict(refit.theta).stacked()[h]
        exact = ((pred - obs.y[h]) / obs.sem[h])[obs.use[h]]
        np.testing.assert_allclose(loho.normalised[rows == h], exact, atol=0.02)
    # the bootstrap's one-step replicates are the full nonlinear refits of the same data
    one_step = bootstrap_theta(res, rows, hd.n_holds, loho.normalised)[:4]
    refits = bootstrap_refits(model, obs, res, rows, loho.normalised, samples=4)
    np.testing.assert_allclose(one_step, refits, atol=0.02 * res.sigma.min())
    assert np.all(np.abs(refits - res.theta).max(axis=0) > 0.2 * res.sigma)  # they do move


def test_sigma_covers_the_error_pooled_over_runs_and_modes(
        athlete: Robot, sample_run: Run, other_run: Run) -> None:
    """The CI-sized coverage check (2 runs x 2 modes x 6 feet); the 24-seed study is in
    benchmarks/bench_calibrate.py. About 95 % of |error| / sigma should fall below 2."""
    z = []
    for run in (sample_run, other_run):
        for mode in ("laser", "imu"):
            cal = calibrate(run.telemetry, athlete, mode=mode, payload_kg=run.payload_kg)
            z.append(np.abs(_rel_error(cal, run)) * cal.springs.k_zz_n_per_m
                     / cal.k_zz_sigma_n_per_m)
    z_all = np.concatenate(z)
    assert np.mean(z_all < 2.0) >= 0.8 and np.mean(z_all < 1.0) >= 0.4, np.round(z_all, 2)
