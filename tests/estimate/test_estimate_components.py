"""The estimator's batched kernels against independent libraries and physics checks."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial import Delaunay
from scipy.spatial.transform import Rotation

from pipeline.estimate import estimate
from pipeline.estimate.attitude import smooth_attitude
from pipeline.estimate.motion import hysteresis, runs
from pipeline.estimate.odometry import procrustes_2d
from pipeline.estimate.statics_pass import com_inside_support
from pipeline.estimate.support import fit_plane
from pipeline.robot.kinematics import leg_kinematics
from tests.estimate.conftest import Case


def test_procrustes_matches_scipy_kabsch() -> None:
    rng = np.random.default_rng(1)
    u = rng.uniform(-2, 2, (50, 5, 2))
    w = np.array([1.0, 1.0, 0.0, 1.0, 1.0])
    yaw_true = rng.uniform(-np.pi, np.pi, 50)
    t_true = rng.uniform(-5, 5, (50, 2))
    anchors = u[0] @ np.array([[1.0, 0.0], [0.0, 1.0]])
    for k in range(3):  # noisy per-sample fits agree with scipy's weighted Kabsch
        c, s = np.cos(yaw_true[k]), np.sin(yaw_true[k])
        anchors = u[k] @ np.array([[c, s], [-s, c]]) + t_true[k] + rng.normal(0, 1e-3, (5, 2))
        yaw, t = procrustes_2d(u[k:k + 1], anchors, w)
        a3 = np.c_[anchors - (w @ anchors) / w.sum(), np.zeros(5)]
        b3 = np.c_[u[k] - (w @ u[k]) / w.sum(), np.zeros(5)]
        rot, _ = Rotation.align_vectors(a3, b3, weights=w)
        assert yaw[0] == pytest.approx(rot.as_euler("ZYX")[0], abs=1e-9)
        assert abs(yaw[0] - yaw_true[k]) < 2e-3 and np.abs(t[0] - t_true[k]).max() < 5e-3


def test_plane_fit_matches_lstsq_and_refuses_collinear() -> None:
    rng = np.random.default_rng(2)
    pts = rng.uniform(-2, 2, (20, 6, 3))
    w = rng.random((20, 6)) > 0.3
    w[:, :3] = True
    coef, ok = fit_plane(pts, w)
    for i in range(20):
        p = pts[i, w[i]]
        ref = np.linalg.lstsq(np.c_[p[:, 0], p[:, 1], np.ones(len(p))], p[:, 2], rcond=None)[0]
        np.testing.assert_allclose(coef[i], ref, atol=1e-9)
    assert ok.all()
    line = np.zeros((1, 4, 3))
    line[0, :, 0] = np.arange(4.0)
    assert not fit_plane(line, np.ones((1, 4), bool))[1][0]


def test_support_polygon_test_matches_scipy_delaunay() -> None:
    rng = np.random.default_rng(4)
    xy = rng.uniform(-2, 2, (400, 6, 2))
    com = rng.uniform(-1.5, 1.5, (400, 2))
    feet = rng.random((400, 6)) < 0.7
    got = com_inside_support(xy, com, feet)
    for i in range(400):
        pts = xy[i, feet[i]]
        want = len(pts) >= 3 and Delaunay(pts).find_simplex(com[i]) >= 0
        assert got[i] == want


def test_hysteresis_and_runs() -> None:
    x = np.array([0, 2, 5, 3, 2, 0.5, 3, 6, 1])
    np.testing.assert_array_equal(hysteresis(x, 4.0, 1.0),
                                  [0, 0, 1, 1, 1, 0, 0, 1, 1])
    np.testing.assert_array_equal(runs(np.array([1, 1, 0, 1, 0, 0, 1], bool)),
                                  [[0, 1], [3, 3], [6, 6]])


def test_attitude_smoother_recovers_drift_and_stays_positive_definite() -> None:
    """A body rocking in roll and pitch, an IMU whose heading drifts by 0.01 deg/s with the
    matching gyro bias, odometry yaw exact: the smoother's tilt beats the raw IMU, the drift
    is recovered and every smoothed covariance is positive definite."""
    rng = np.random.default_rng(5)
    t = np.arange(0, 120, 0.01)
    roll = np.radians(1.0) * np.sin(2 * np.pi * t / 17)
    pitch = np.radians(0.7) * np.sin(2 * np.pi * t / 11 + 1)
    yaw = np.radians(10.0) * np.sin(2 * np.pi * t / 60)
    true = Rotation.from_euler("ZYX", np.c_[yaw, pitch, roll])
    drift = np.radians(0.01)
    noise = Rotation.from_rotvec(rng.normal(0, np.radians(0.05), (t.size, 3)))
    meas = Rotation.from_rotvec(np.outer(t, [0, 0, drift])) * noise * true
    rel = (true[:-1].inv() * true[1:]).as_rotvec() / np.diff(t)[:, None]
    gyro = np.vstack([rel, rel[-1:]]) + true.inv().apply([0, 0, drift])
    gyro += rng.normal(0, np.radians(0.02), gyro.shape)
    att = smooth_attitude(t, meas.as_quat(), gyro, yaw)
    assert att is not None
    assert att.min_eigenvalue > 0
    assert att.gyro_bias_rad_s[2] == pytest.approx(drift, rel=0.05)
    err = np.abs(att.roll_rad - roll).max(), np.abs(att.pitch_rad - pitch).max()
    assert max(err) < np.radians(0.02)  # the raw IMU is off by up to ~0.2 deg


def test_forces_balance_the_weight_at_the_sagged_pose(sample_sway: Case) -> None:
    """Equilibrium residual (eqs. 2.5-2.6): sum of forces = weight, moments about the CoM
    of the sagged robot vanish -- for the spring-mass and the pseudo-inverse forces."""
    est, robot = sample_sway.est, sample_sway.robot
    rows = np.arange(0, len(est), 7)
    pre = leg_kinematics(robot, est.base_pose_presag[rows], est.q[rows], jacobians=False,
                         gravity=False)
    for forces in (est.forces[rows], est.forces_pinv[rows]):
        total = forces.sum(axis=1)
        np.testing.assert_allclose(total, np.broadcast_to([0, 0, robot.weight_n], total.shape),
                                   atol=1e-6 * robot.weight_n)
    arm = pre.contact_world_m - pre.com_world_m[:, None]
    assert np.abs(np.cross(arm, est.forces_pinv[rows]).sum(axis=1)).max() < 1e-6 * 1e4
    # spring-mass: the body turned by the sag R = q_sagged q_presag^-1 about the CoM
    sag = (Rotation.from_quat(est.base_pose[rows, 3:])
           * Rotation.from_quat(est.base_pose_presag[rows, 3:]).inv())
    turned = np.stack([sag.apply(arm[:, leg]) for leg in range(robot.n_legs)], axis=1)
    moment = np.cross(turned, est.forces[rows]).sum(axis=1)
    assert np.abs(moment).max() < 1e-6 * robot.weight_n * 3.0
    assert sag.magnitude().max() > 1e-3  # the sag rotation is not negligible here


def test_unknown_joint_angles_make_samples_invalid_not_nan(sample_reference: Case) -> None:
    tel = sample_reference.tel
    q = tel.q.copy()
    t = tel.t - tel.t[0]
    legs4 = (t > 0.8) & (t < 1.2)
    leg1 = (t > 40.0) & (t < 40.3)
    for leg in (1, 2, 3, 4):
        q[legs4, tel.joint_names.index(f"leg{leg}_knee_pitch")] = np.nan
    q[leg1, tel.joint_names.index("leg1_ankle_pitch")] = np.nan
    est = estimate(replace(tel, q=q), sample_reference.robot, springs=sample_reference.springs)
    assert not est.valid[legs4 | leg1].any()
    assert est.valid[(t > 3.0) & (t < 39.0)].all()
    assert np.isfinite(est.base_pose).all() and np.isfinite(est.q).all()
    assert any("joint angles are unknown" in w for w in est.warnings)


def test_pinv_forces_isolate_a_degenerate_support() -> None:
    from pipeline.estimate.statics_pass import pinv_forces
    from pipeline.statics.pseudoinverse import zero_interaction_forces

    rng = np.random.default_rng(6)
    p = np.zeros((5, 4, 3))
    p[..., :2] = rng.uniform(-1.5, 1.5, (5, 4, 2))
    p[2, :, 1] = 0.0  # sample 2: all feet on one line
    com = np.tile([0.0, 0.0, 1.5], (5, 1))
    loaded = np.ones((5, 4), bool)
    f = pinv_forces(p, com, 1000.0, loaded)
    assert np.isnan(f[2]).all() and np.isfinite(np.delete(f, 2, axis=0)).all()
    good = [0, 1, 3, 4]
    np.testing.assert_allclose(f[good], zero_interaction_forces(p[good], com[good], 1000.0,
                                                                loaded[good]))
