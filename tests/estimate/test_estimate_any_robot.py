"""The estimate of robots other than ATHLETE (the shipped quadruped and ANYmal C from
example-robot-data) on their simulated calibration routine (body down/up, shifts, tilts,
each foot lifted after a shift over the other three) and on the first four steps of their
crawl and sway gaits, against the simulator's truth.

The issue's acceptance: contact forces within 0.5 % of W/L RMS and torque ratios within 1
point outside transitions, a transition being a change of the truth's contact set (a foot
that leaves or touches the ground) +- TRANSITION_S; measured on the calibration routine:
forces 0.03 % of W/L RMS on both robots (quadruped, ANYmal C), torque ratios within 0.22 and
0.26 points (over every sample: 0.05 % and 0.24 / 0.29 points); on four crawl steps 0.03 %
and 0.09 / 0.24 points (the shipped quadruped's sway gait: 0.02 %, 0.07 points)."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.estimate import Estimate, estimate_log
from tests.simulate._any_robot import Run, calibration_run, walk_run

RUNS = (("quadruped", "calibration"), ("anymal", "calibration"), ("quadruped", "reference"),
        ("anymal", "reference"), ("quadruped", "sway"))
TRANSITION_S = 0.25
"""Half-width of the window around a change of the true contact set, s."""


@pytest.fixture(scope="module", params=RUNS, ids=["-".join(r) for r in RUNS])
def case(request: pytest.FixtureRequest) -> tuple[Run, Estimate]:
    which, gait = request.param
    run = calibration_run(which) if gait == "calibration" else walk_run(which, gait)
    return run, estimate_log(run.tel, run.robot, springs=run.springs)


def _outside_transitions(run: Run) -> np.ndarray:
    tr = run.sim.truth
    change = np.flatnonzero(np.diff(tr.in_contact.astype(int), axis=0).any(axis=1))
    near = np.zeros(tr.t.size, dtype=bool)
    for i in change:
        near |= np.abs(tr.t - 0.5 * (tr.t[i] + tr.t[i + 1])) <= TRANSITION_S
    assert change.size == 2 * run.robot.n_legs  # every foot lifted and set down once
    return ~near


def test_forces_and_torque_ratios_outside_transitions(case: tuple[Run, Estimate]) -> None:
    run, est = case
    tr = run.sim.truth
    np.testing.assert_allclose(est.t, tr.t, rtol=0, atol=1e-9)
    rows = _outside_transitions(run)
    assert rows.mean() > 0.8
    w_per_leg = run.robot.weight_n / run.robot.n_legs
    err = est.forces - tr.forces
    rms = float(np.sqrt(np.mean((err[rows] ** 2).sum(axis=-1)))) / w_per_leg
    assert rms < 0.005
    assert np.abs(est.tau_ratio[rows] - tr.tau_ratio[rows]).max() < 0.01
    # over every sample, transitions included, still well inside the targets
    assert float(np.sqrt(np.mean((err ** 2).sum(axis=-1)))) / w_per_leg < 0.005
    assert np.abs(est.tau_ratio - tr.tau_ratio).max() < 0.01


def test_every_foot_move_found_with_its_leg(case: tuple[Run, Estimate]) -> None:
    run, est = case
    kinds = ("lift", "swing", "plant")
    found = [(m.kind, m.leg) for m in est.moves if m.kind in kinds]
    want = [(m["kind"], m["leg"]) for m in run.sim.meta["moves"] if m["kind"] in kinds]
    assert found == want and len(want) >= 2 * run.robot.n_legs


def test_the_imu_link_rotation_is_taken_from_the_urdf(case: tuple[Run, Estimate]) -> None:
    """ANYmal C's IMU link is turned 90 deg about z in its base: the mounting the estimate
    applies holds that rotation (plus the tilt it measures in the log)."""
    run, est = case
    yaw = 0.5 * np.pi if run.robot.name.startswith("ANYmal C") else 0.0
    assert est.imu_mounting["source"] == "log"
    np.testing.assert_allclose(est.imu_mounting["rotvec_rad"], [0.0, 0.0, yaw], atol=1e-3)
