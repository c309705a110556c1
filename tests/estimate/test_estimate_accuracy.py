"""The issue's accuracy targets against the simulator's truth, on the sample logs and on logs
made other ways (payload, rates, timing, noise, bias, IMU clock, standing pose, Tweels, no
holds, no IMU, the calibration routine's tilted poses and in-place lifts). Outside lift/plant
transitions (+-0.5 s): forces RMS <= 0.5 % of weight/6, torque ratios within 1 point at
every sample, loaded feet wrong on <= 0.1 % of samples; over all samples: forces RMS <= 1 %
of weight/6, ratios within 2 points; every lift, swing and plant found with the right leg;
the torque bias within 3 sigma of the injected one."""

from __future__ import annotations

import numpy as np
import pytest

from tests.estimate.conftest import Case

CASES = ("sample_reference", "sample_sway", "sample_ros1", "sample_ros2", "sample_calibration",
         "payload_fast", "payload_off_centre", "low_tweel", "no_imu")


def transitions(case: Case) -> np.ndarray:
    """(N,) bool: within 0.5 s of a true lift or plant move."""
    t = case.est.t
    out = np.zeros(t.size, dtype=bool)
    for m in case.moves:
        if m["kind"] in ("lift", "plant"):
            out |= (t >= m["t_start"] - 0.5) & (t <= m["t_end"] + 0.5)
    return out


def force_rms_frac(case: Case, rows: np.ndarray) -> float:
    err = case.est.forces[rows] - case.truth["forces"][rows]
    return float(np.sqrt(np.mean((err ** 2).sum(axis=-1))) / (case.robot.weight_n / 6))


@pytest.fixture(params=CASES)
def case(request: pytest.FixtureRequest) -> Case:
    return request.getfixturevalue(request.param)


def test_same_clock_and_all_valid(case: Case) -> None:
    np.testing.assert_allclose(case.est.t, case.truth["t"], rtol=0, atol=1e-9)
    assert case.est.valid.all()
    assert np.isfinite(case.est.forces).all() and np.isfinite(case.est.tau).all()


def test_forces_torque_ratios_and_contacts_outside_transitions(case: Case) -> None:
    rows = ~transitions(case)
    assert rows.sum() > 0.3 * rows.size
    assert force_rms_frac(case, rows) <= 0.005
    assert np.abs(case.est.tau_ratio[rows] - case.truth["tau_ratio"][rows]).max() <= 0.01
    wrong = (case.est.in_contact[rows] != case.truth["in_contact"][rows]).mean()
    assert wrong <= 0.001


def test_forces_and_torque_ratios_over_all_samples(case: Case) -> None:
    rows = np.ones(case.est.t.size, dtype=bool)
    assert force_rms_frac(case, rows) <= 0.01
    assert np.abs(case.est.tau_ratio - case.truth["tau_ratio"]).max() <= 0.02


def test_every_foot_move_found_with_its_leg(case: Case) -> None:
    truth = [(m["kind"], m["leg"], m["t_start"], m["t_end"]) for m in case.moves
             if m["kind"] != "shift"]
    found = [(m.kind, m.leg, m.t_start, m.t_end) for m in case.est.moves if m.kind != "shift"]
    assert [(k, leg) for k, leg, *_ in found] == [(k, leg) for k, leg, *_ in truth]
    for (_, _, a, b), (_, _, ta, tb) in zip(found, truth, strict=True):
        assert abs(a - ta) < 0.35 and abs(b - tb) < 0.35  # timed from the data


def test_bias_within_three_sigma(case: Case) -> None:
    """Every joint's bias within 3 sigma on the shipped logs. The injected bias is averaged
    with white sensor noise, so over 36 joints a 3-sigma excursion has ~10 % odds even for an
    exact model: on the other logs at most one joint may pass 3 sigma, none 4 sigma, and the
    z-scores must scatter like a unit normal (sigma neither too small nor too large)."""
    z = (case.est.effort_bias - case.bias) / case.est.effort_bias_sigma
    if case.name in ("walk_reference", "walk_sway", "walk_reference_ros1",
                     "walk_reference_ros2", "calibration"):
        assert np.all(np.abs(z) <= 3.0), np.abs(z).max()
    else:
        assert (np.abs(z) > 3.0).sum() <= 1 and np.abs(z).max() <= 4.0, np.abs(z).max()
    assert 0.5 <= np.sqrt(np.mean(z ** 2)) <= 1.6
    assert np.all(case.est.effort_bias_sigma < 0.01 * case.robot.tau_max_nm)


def test_measured_torque_is_bias_corrected(case: Case) -> None:
    est = case.est
    resid = est.tau_measured - case.truth["tau"]
    noise = case.tel.effort - case.bias - case.truth["tau"]  # the sensor noise itself
    # after removing the estimated bias the measured torque is the truth plus the sensor
    # noise plus the bias error (test_bias_within_three_sigma bounds that)
    np.testing.assert_allclose(resid - noise, np.broadcast_to(case.bias - est.effort_bias,
                                                               resid.shape), atol=1e-9)
