"""Issue 17 item 3: the estimator on logs whose sensors differ from the simulator's defaults,
each a three-step reference walk: 12-bit encoders, 0.1 deg constant encoder zero offsets,
10 Hz joint states, 5x the encoder and IMU noise, an IMU mounted 2 deg off the body axes,
1 s gaps in the joint states and in the IMU. Targets against the truth: forces <= 1 % of W/L
RMS and torque ratios within 1.5 points outside lift/plant transitions (+-0.5 s, as in
test_estimate_accuracy); every move found with its leg and none invented (shifts included);
no estimate sample inside a joint-state gap, no IMU reading used inside an IMU gap. The
noise the estimator measured is checked against what the simulator injected."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.cli.main import main
from pipeline.estimate import estimate
from pipeline.estimate.noise import SPEED_WINDOW_S
from pipeline.estimate.smoothing import smooth
from pipeline.fileio.springs_file import springs_file_text
from pipeline.gait import plan_reference_gait
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import default_robot
from pipeline.simulate import SimulationConfig, first_steps, true_springs
from pipeline.statics.torques import joint_torques, torque_ratios
from tests.estimate.conftest import Case, simulated_case
from tests.estimate.test_estimate_accuracy import force_rms_frac, transitions

VARIANTS: dict[str, dict[str, object]] = {
    "enc12": {"encoder_resolution_rad": 2 * math.pi / 4096},
    "offsets": {"encoder_offset_deg": 0.1},
    "rate10": {"joint_rate_hz": 10.0},
    "noise5": {"encoder_noise_deg": 0.05, "velocity_noise_deg_s": 0.25, "imu_noise_deg": 0.25,
               "gyro_noise_deg_s": 0.1, "accel_noise_m_s2": 0.1},
    "imu2": {"imu_mount_roll_deg": 2.0},
    "gaps": {"joint_gaps_s": ((9.0, 1.0),), "imu_gaps_s": ((15.0, 1.0),)},
    "all": {"encoder_resolution_rad": 2 * math.pi / 4096, "encoder_offset_deg": 0.1,
            "encoder_noise_deg": 0.05, "velocity_noise_deg_s": 0.25, "imu_noise_deg": 0.25,
            "gyro_noise_deg_s": 0.1, "accel_noise_m_s2": 0.1, "imu_mount_roll_deg": 2.0,
            "joint_gaps_s": ((9.0, 1.0),), "imu_gaps_s": ((15.0, 1.0),)},
}


@pytest.fixture(scope="module")
def variant_logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Case]:
    tmp = tmp_path_factory.mktemp("variants")
    robot = default_robot()
    plan = first_steps(plan_reference_gait(robot), 3)
    springs = true_springs(robot.n_legs, np.random.default_rng(12))
    return {name: simulated_case(tmp, name, robot, plan, springs,
                                 SimulationConfig(seed=17, **kw))  # type: ignore[arg-type]
            for name, kw in VARIANTS.items()}


@pytest.fixture(params=list(VARIANTS))
def variant(request: pytest.FixtureRequest, variant_logs: dict[str, Case]) -> Case:
    return variant_logs[request.param]


def unavoidable_ratio_error(case: Case) -> np.ndarray:
    """(N, J) torque-ratio error of the true pose and forces evaluated at the logged angles:
    what not knowing the encoders' zero offsets costs any estimator (the offsets measured as
    the median of logged minus true angles)."""
    q_log = case.tel.q[:, [case.tel.joint_names.index(n) for n in case.robot.joint_names]]
    offset = np.median(q_log - case.truth["q"], axis=0)
    kin = leg_kinematics(case.robot, case.truth["base_pose"], case.truth["q"] + offset)
    assert kin.gravity_torque_nm is not None and kin.jacobian is not None
    tau = joint_torques(kin.gravity_torque_nm, kin.jacobian, case.truth["forces"])
    return np.abs(torque_ratios(tau, case.robot.tau_max_nm) - case.truth["tau_ratio"])


def test_forces_and_torque_ratios_outside_transitions(variant: Case) -> None:
    """Forces <= 1 % of W/L RMS, ratios within 1.5 points; with 0.1 deg encoder zero offsets
    the ratios cannot beat what the offsets alone cost (1.3 points here, with the true pose
    and forces): there the estimate may add 0.25 points to that (1 point with every variant
    at once: the 5x noise on top)."""
    est, truth = variant.est, variant.truth
    np.testing.assert_allclose(est.t, truth["t"], rtol=0, atol=1e-9)
    rows = ~transitions(variant) & est.valid
    assert rows.sum() > 0.3 * rows.size
    assert force_rms_frac(variant, rows) <= 0.01
    err = np.abs(est.tau_ratio[rows] - truth["tau_ratio"][rows]).max()
    if variant.name in ("offsets", "all"):
        floor = unavoidable_ratio_error(variant)[rows].max()
        extra = 0.0025 if variant.name == "offsets" else 0.01
        assert 0.01 < floor < 0.015 and err <= floor + extra, (err, floor)
    else:
        assert err <= 0.015


def test_every_move_found_none_invented(variant: Case) -> None:
    truth = [(m["kind"], m["leg"] or 0) for m in variant.moves]
    assert [(m.kind, m.leg) for m in variant.est.moves] == truth
    t = variant.est.t
    step = np.diff(t)
    holes = [(t[i], t[i + 1]) for i in np.flatnonzero(step > 3 * np.median(step))]

    def off(found: float, t_true: float) -> float:
        """Timing error; an instant hidden in a gap is seen at one of the gap's edges."""
        for a, b in holes:
            if a < t_true < b:
                return min(abs(found - a), abs(found - b))
        return abs(found - t_true)

    for m, tm in zip(variant.est.moves, variant.moves, strict=True):
        if m.kind != "shift":
            assert off(m.t_start, tm["t_start"]) < 0.35 and off(m.t_end, tm["t_end"]) < 0.35


def test_no_sample_in_a_joint_gap_and_no_imu_in_an_imu_gap(variant_logs: dict[str, Case]
                                                          ) -> None:
    case = variant_logs["gaps"]
    t = case.est.t - case.est.t[0]
    assert not ((t > 9.0 + 0.02) & (t < 10.0 - 0.02)).any()  # no row, so none valid
    gaps = {g["topic"]: (g["start_s"], g["end_s"]) for g in case.est.noise["gaps"]}
    assert set(gaps) == {"/joint_states", "/imu/data"}
    inside = (t > 15.05) & (t < 15.95)
    assert inside.sum() > 30
    assert not case.est.attitude_from_imu[inside].any()
    assert np.isnan(case.est.tilt_disagreement_rad[inside]).all()  # no IMU to compare with


def test_noise_measured_from_the_log(variant_logs: dict[str, Case]) -> None:
    """The encoder quantum, noise and rate the estimator found are the injected ones, and
    the thresholds grow with them (above the size floors of a default log)."""
    enc12 = variant_logs["enc12"].est.noise
    quanta = np.array([j["quantum_rad"] for j in enc12["joints"]])
    moved = quanta > 0  # joints that never leave one tick (the rolls of a straight walk) show none
    assert moved.sum() >= 18
    np.testing.assert_allclose(quanta[moved], 2 * math.pi / 4096, rtol=1e-6)
    noisy = variant_logs["noise5"].est.noise
    sigma = np.degrees([j["sigma_rad"] for j in noisy["joints"]])
    assert abs(np.median(sigma) - 0.05) < 0.005
    assert variant_logs["rate10"].est.noise["rate_hz"] == pytest.approx(10.0, rel=1e-3)
    base = variant_logs["imu2"].est.noise["thresholds"]  # default encoders
    for log in (enc12, noisy):
        assert log["thresholds"]["speed_on_m_s"] > 2 * base["speed_on_m_s"]
    assert noisy["thresholds"]["shift_window_s"] > base["shift_window_s"]


def test_imu_mounting_measured_and_given(variant_logs: dict[str, Case]) -> None:
    """The 2 deg mounting is measured from the log's resting stances; given instead (as a
    calibration in imu mode carries it), the tilt cross-check is back at its noise."""
    case = variant_logs["imu2"]
    true_m = Rotation.from_euler("xyz", [2.0, 0.0, 0.0], degrees=True)
    found = Rotation.from_rotvec(case.est.imu_mounting["rotvec_rad"])
    assert case.est.imu_mounting["source"] == "log"
    tilt_err = np.degrees(np.arccos(np.clip(
        (found.apply([0, 0, 1.0]) * true_m.apply([0, 0, 1.0])).sum(), -1, 1)))
    assert tilt_err < 0.03
    given = estimate(case.tel, default_robot(), springs=case.springs,
                     imu_mounting_rotvec_rad=true_m.as_rotvec())
    assert given.imu_mounting["source"] == "given"
    assert np.degrees(np.nanmedian(given.tilt_disagreement_rad)) < 0.1
    assert not given.tilt_flagged.any()




def test_cli_reads_the_mounting_from_the_springs_file(variant_logs: dict[str, Case],
                                                      tmp_path: Path) -> None:
    """``swaylab estimate --springs`` with an ``[imu]`` table applies that mounting (and
    ``--imu-mounting-deg`` overrides it): the tilt cross-check is back at its noise."""
    case = variant_logs["imu2"]
    true_m = Rotation.from_euler("xyz", [2.0, 0.0, 0.0], degrees=True).as_rotvec()
    springs = tmp_path / "springs.toml"
    springs.write_text(springs_file_text(case.springs, imu_mounting_rotvec_rad=true_m),
                       encoding="utf-8")
    log = case.tel.metadata.source
    assert main(["estimate", log, "-o", str(tmp_path / "a"), "--springs", str(springs)]) == 0
    meta = json.loads((tmp_path / "a" / "estimate.json").read_text(encoding="utf-8"))
    assert meta["imu_mounting"]["source"] == "given"
    np.testing.assert_allclose(meta["imu_mounting"]["rotvec_rad"], true_m, rtol=1e-12)
    assert meta["tilt_flagged_samples"] == 0
    with np.load(tmp_path / "a" / "estimate.npz") as z:
        assert np.degrees(np.nanmedian(z["tilt_disagreement_rad"])) < 0.1
    assert meta["noise"]["thresholds"]["clear_up_m"] > 0
    assert main(["estimate", log, "-o", str(tmp_path / "b"), "--springs", str(springs),
                 "--imu-mounting-deg", "0,0,0", "--ground", "flat"]) == 0
    meta_b = json.loads((tmp_path / "b" / "estimate.json").read_text(encoding="utf-8"))
    assert meta_b["imu_mounting"]["rotvec_rad"] == [0.0, 0.0, 0.0]
    with np.load(tmp_path / "b" / "estimate.npz") as z:  # a 2 deg mounting taken as none
        assert abs(np.degrees(np.nanmedian(z["tilt_disagreement_rad"])) - 2.0) < 0.2
    # --ground auto (the default): a given mounting 2 deg off looks like a 2 deg slope (a
    # tilted IMU on level ground and a parallel chassis on a slope log alike); it says so
    assert main(["estimate", log, "-o", str(tmp_path / "c"), "--springs", str(springs),
                 "--imu-mounting-deg", "0,0,0", "--overwrite"]) == 0
    meta_c = json.loads((tmp_path / "c" / "estimate.json").read_text(encoding="utf-8"))
    ter = meta_c["segments"][0]["terrain"]
    assert ter["ground"] == "slope" and abs(np.degrees(ter["slope_rad"]) - 2.0) < 0.2
    assert "mounting off by that angle" in ter["reason"]


@pytest.mark.parametrize("name", ["noise5", "imu2"])
def test_propagated_noise_predicts_the_foot_speed_scatter(variant_logs: dict[str, Case],
                                                          name: str) -> None:
    """The encoder noise carried through the leg Jacobian and the smoothing filters
    (``derived.speed_sigma_m_s``, the noisiest foot) is the scatter of the feet's speeds the
    estimator sees while the robot stands still: within 20 % on the noisiest foot."""
    case = variant_logs[name]
    est = case.est
    ident = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    centres = leg_kinematics(case.robot, ident, est.q, jacobians=False,
                             gravity=False).foot_world_m
    vel = smooth(est.t - est.t[0], centres, SPEED_WINDOW_S, deriv=1)
    rms = np.sqrt((vel[est.still] ** 2).sum(axis=-1).mean(axis=0))
    assert est.still.sum() > 150  # the initial and final holds
    predicted = est.noise["derived"]["speed_sigma_m_s"]
    assert abs(rms.max() / predicted - 1.0) < 0.2, (rms, predicted)
