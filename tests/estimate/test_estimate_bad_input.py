"""Bad input: another robot's joints, too short a log, feet that cannot carry the robot,
broken and mis-scaled torque sensors, no IMU."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pipeline.estimate import EstimateError, estimate
from pipeline.estimate.errors import JointMismatchError, TelemetryValueError
from pipeline.gait import plan_reference_gait
from pipeline.logio import SensorStreams
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot, default_robot
from pipeline.simulate import SimulationConfig, first_steps, true_springs
from tests._support import with_joint_states
from tests.estimate.conftest import Case, simulated_case


def test_another_robots_joints_are_named(sample_reference: Case, quadruped: Robot) -> None:
    with pytest.raises(JointMismatchError) as exc:
        estimate(sample_reference.tel, quadruped)
    assert isinstance(exc.value, EstimateError)
    missing = [n for n in quadruped.joint_names if n not in sample_reference.tel.joint_names]
    assert missing and all(n in str(exc.value) for n in missing[:8])
    renamed = replace(sample_reference.tel, joint_names=tuple(
        n.replace("leg4_", "arm4_") for n in sample_reference.tel.joint_names))
    with pytest.raises(JointMismatchError, match=r"leg4_hip_yaw.*leg4_ankle_roll"):
        estimate(renamed, default_robot())


def test_joint_order_of_the_log_does_not_matter(sample_reference: Case) -> None:
    tel = sample_reference.tel
    perm = np.random.default_rng(0).permutation(len(tel.joint_names))
    shuffled = replace(tel, joint_names=tuple(tel.joint_names[i] for i in perm),
                       q=tel.q[:, perm], qd=tel.qd[:, perm], effort=tel.effort[:, perm])
    est = estimate(shuffled, sample_reference.robot, springs=sample_reference.springs)
    np.testing.assert_allclose(est.tau, sample_reference.est.tau, rtol=0, atol=1e-9)


def test_too_short_a_log(sample_reference: Case) -> None:
    tel = sample_reference.tel
    short = replace(tel, t=tel.t[:3], stamp_ns=tel.stamp_ns[:3], q=tel.q[:3], qd=tel.qd[:3],
                    effort=tel.effort[:3], imu_quat_xyzw=tel.imu_quat_xyzw[:3],
                    gyro=tel.gyro[:3], accel=tel.accel[:3])
    with pytest.raises(TelemetryValueError, match="3 joint-state samples"):
        estimate(short, default_robot())


def _lift_legs(case: Case, legs: tuple[int, ...], t0: float, t1: float) -> tuple[np.ndarray,
                                                                                  np.ndarray]:
    """Telemetry q with ``legs`` (1-based) raised by 0.5 rad of hip pitch over [t0, t1] s
    (smooth 0.3 s ramps before and after); returns q and the plateau rows."""
    tel = case.tel
    q = tel.q.copy()
    t = tel.t - tel.t[0]
    ramp = np.clip(np.minimum(t - (t0 - 0.3), (t1 + 0.3) - t) / 0.3, 0.0, 1.0)
    for leg in legs:
        q[:, tel.joint_names.index(f"leg{leg}_hip_pitch")] -= 0.5 * ramp
    return q, ramp == 1.0


@pytest.mark.xfail(strict=True, reason="three or more feet lifted at once move together in "
                   "{R} like a body shift; the footfall tracker then loses their ground heights "
                   "after they come down (issue 17, item 2: not handled yet)")
@pytest.mark.parametrize("legs", [(1, 2, 3, 4), (1, 2, 3)])
def test_unsupported_samples_are_flagged_not_silent(sample_reference: Case,
                                                    legs: tuple[int, ...]) -> None:
    """Four feet up: two resolvable feet; three adjacent feet up: the robot would tip."""
    q, rows = _lift_legs(sample_reference, legs, 0.6, 1.3)
    robot = sample_reference.robot
    feet = leg_kinematics(robot, np.array([0, 0, 0, 0, 0, 0, 1.0]), q[rows],
                          jacobians=False, gravity=False).foot_world_m
    assert (feet[:, np.array(legs) - 1, 2].min() - feet[:, 5, 2].max()) > 0.15  # really up
    est = estimate(replace(sample_reference.tel, q=q), robot, springs=sample_reference.springs)
    assert not est.valid[rows].any()
    assert est.valid[est.t - est.t[0] > 2.0].all()
    bad = ~est.valid
    assert np.isnan(est.forces[bad]).all() and np.isnan(est.tau[bad]).all()
    assert np.isnan(est.max_tau_ratio[bad]).all() and (est.critical_joint[bad] == -1).all()
    assert np.isfinite(est.forces[est.valid]).all()
    assert np.isfinite(est.base_pose).all()  # the IMU carries the attitude there
    assert any("not valid" in w for w in est.warnings)


@pytest.fixture(scope="module")
def defective(logs_dir: Path) -> Case:
    """Two reference steps; leg2 knee pitch sensor reads 1.3x, leg5 ankle roll is stuck."""
    robot = default_robot()
    plan = first_steps(plan_reference_gait(robot), 2)
    springs = true_springs(robot.n_legs, np.random.default_rng(12))

    def hook(streams: SensorStreams) -> SensorStreams:
        effort = np.array(streams.joint_states.effort)
        names = list(streams.joint_states.names)
        effort[:, names.index("leg2_knee_pitch")] *= 1.3
        effort[:, names.index("leg5_ankle_roll")] = 12.0
        return with_joint_states(streams, effort=effort)

    return simulated_case(logs_dir, "defective", robot, plan, springs,
                          SimulationConfig(seed=17), streams_hook=hook)


def test_broken_and_misscaled_sensors_flagged_by_name(defective: Case) -> None:
    flags = {f["joint"]: f["reason"] for f in defective.est.flagged_sensors}
    assert flags == {"leg2_knee_pitch": "mis-scaled", "leg5_ankle_roll": "stuck"}
    gain = next(f["gain"] for f in defective.est.flagged_sensors if f["reason"] == "mis-scaled")
    assert gain == pytest.approx(1.3, abs=0.03)
    assert sum("leg2_knee_pitch" in w for w in defective.est.warnings) == 1


def test_no_imu_is_kinematics_only(no_imu: Case) -> None:
    est = no_imu.est
    assert est.attitude_source == "kinematics only" and est.yaw_drift_rad_s is None
    assert np.isnan(est.tilt_disagreement_rad).all() and not est.tilt_flagged.any()
    assert any("no IMU" in w for w in est.warnings)


def test_a_foot_set_down_short_is_planted_on_its_own_ground(sample_reference: Case) -> None:
    """Foot 6 set down a few mm short of the plane of the others (a bump under it) and held
    there until its next step: planted, loaded, its footfall as high as the encoders put it
    (a foot lifted and held in the air is another matter: it never comes down)."""
    tel = sample_reference.tel
    t = tel.t - tel.t[0]
    q = tel.q.copy()
    up = np.clip((t - 6.0) / 0.4, 0, 1) * np.clip((44.0 - t) / 0.4, 0, 1)
    col = tel.joint_names.index("leg6_hip_pitch")
    q[:, col] -= 0.009 * up
    robot = sample_reference.robot
    est = estimate(replace(tel, q=q), robot, springs=sample_reference.springs)
    i = int(np.searchsorted(t, 10.0))
    identity = np.array([0, 0, 0, 0, 0, 0, 1.0])
    z = [leg_kinematics(robot, identity, qq[None], jacobians=False,
                        gravity=False).foot_world_m[0, 5, 2] for qq in (tel.q[i], q[i])]
    step1 = next(f for f in est.footfalls if f.leg == 6 and f.step == 1)
    assert step1.ground_z_m == pytest.approx(z[1] - z[0], abs=5e-4)
    assert est.in_contact[(t > 7.0) & (t < 40.0), 5].all()
    assert not any(w.startswith("foot") for w in est.warnings)
    assert not any(w.startswith("foot") for w in sample_reference.est.warnings)


def test_healthy_sensors_of_the_sample_walks_are_not_flagged(sample_reference: Case,
                                                             sample_sway: Case) -> None:
    """The simulator's torque sensors are exact up to bias and noise: none may be named."""
    for case in (sample_reference, sample_sway):
        assert case.est.flagged_sensors == [], (case.name, case.est.flagged_sensors)


def test_default_springs_judge_no_sensor_by_the_model_and_say_so(sample_reference: Case,
                                                                  defective: Case) -> None:
    """Without springs the model the sensors are held against is wrong (4 kgf/mm for tires
    of 2.4-5.3 kgf/mm): on the healthy sample walk it named 5 of 36 sensors noisy. Only a
    stuck sensor (no model needed) is named; the estimate says the rest was not judged."""
    est = estimate(sample_reference.tel, sample_reference.robot)
    assert est.flagged_sensors == [] and not est.sensors_judged
    assert est.to_dict()["sensor_judgement"] == "not judged: default springs"
    assert sum("default springs" in w and "not judged" in w for w in est.warnings) == 1
    broken = estimate(defective.tel, defective.robot)
    assert {f["joint"]: f["reason"] for f in broken.flagged_sensors} == {
        "leg5_ankle_roll": "stuck"}
    # springs that are themselves the default, as `swaylab run` passes without calibration
    same = estimate(sample_reference.tel, sample_reference.robot,
                    springs=est.springs, judge_sensors=False)
    assert not same.sensors_judged and same.flagged_sensors == []
    assert sample_reference.est.sensors_judged  # the true springs: judged
    assert not any("default springs" in w for w in sample_reference.est.warnings)
