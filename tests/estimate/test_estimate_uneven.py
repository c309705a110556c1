"""Uneven ground: the planted feet are not coplanar, so the support plane cannot give the
tilt; the IMU measures the first stance's ground heights (sag taken off) and the feet, each
lowered by its own height, give it. A robot standing still with bumps and dips of up to
12 mm under three feet, telemetry built directly (encoders with 0.01 deg noise, IMU attitude
of the sagged body with 0.05 deg noise), truth from the spring-mass model with every foot on
its own ground."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.estimate import estimate
from pipeline.ingest.telemetry import IngestMetadata, Telemetry
from pipeline.robot.ik import solve_ik
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import default_robot
from pipeline.robot.poses import driving_pose, symmetric_footprint
from pipeline.statics.compliant import apply_sag, solve_compliant
from pipeline.statics.springs import Springs

BUMPS_M = np.array([0.0, 0.012, 0.0, -0.010, 0.006, 0.0])


@pytest.fixture(scope="module")
def standing() -> tuple[Telemetry, dict[str, np.ndarray]]:
    robot = default_robot()
    base, q0 = driving_pose(robot)
    feet = symmetric_footprint(robot)
    feet[:, 2] = BUMPS_M
    q = solve_ik(robot, base, feet[None], q0)[0]
    springs = Springs.uniform(robot.n_legs)
    kin = leg_kinematics(robot, base, q, jacobians=False, gravity=False)
    sol = solve_compliant(kin.contact_world_m, kin.com_world_m, robot.weight_n, springs)
    sagged = apply_sag(base[None], kin.com_world_m, sol.sag_translation_m, sol.sag_rotvec_rad)
    rng = np.random.default_rng(3)
    n = 600
    t = 1.7e9 + np.arange(n) / 50.0
    qs = q + rng.normal(0, np.radians(0.01), (n, q.size))
    att = (Rotation.from_rotvec(rng.normal(0, np.radians(0.05), (n, 3)))
           * Rotation.from_quat(np.repeat(sagged[:, 3:], n, axis=0))).as_quat()
    zeros = np.zeros((n, q.size))
    tel = Telemetry(t=t, stamp_ns=(t * 1e9).astype(np.int64), joint_names=robot.joint_names,
                    q=qs, qd=zeros, effort=zeros, imu_quat_xyzw=att,
                    gyro=rng.normal(0, np.radians(0.02), (n, 3)), accel=np.zeros((n, 3)),
                    corner_heights={}, tire_compressions={},
                    metadata=IngestMetadata(source="synthetic", format="test", topics={}))
    return tel, {"forces": sol.forces_world_n[0], "pose": sagged[0]}


def test_imu_carries_the_tilt_on_uneven_ground(standing: tuple[Telemetry, dict]) -> None:
    tel, truth = standing
    robot = default_robot()
    est = estimate(tel, robot)
    w6 = robot.weight_n / 6
    assert est.valid.all()
    heights = np.array([f.ground_z_m for f in sorted(est.footfalls, key=lambda f: f.leg)])
    assert len(est.footfalls) == 6 and all(f.step == 0 for f in est.footfalls)
    np.testing.assert_allclose(heights, BUMPS_M - BUMPS_M.mean(), atol=0.002)
    err = est.forces - truth["forces"]
    rms = float(np.sqrt(np.mean((err ** 2).sum(axis=-1))))
    assert rms <= 0.01 * w6
    tilt = Rotation.from_quat(est.base_pose[:, 3:]) * Rotation.from_quat(truth["pose"][3:]).inv()
    assert np.degrees(tilt.magnitude()).max() < 0.05
    # without the IMU the best-fit plane of the uneven feet sets the tilt: worse
    blind = estimate(Telemetry(**{**tel.__dict__,
                                  "imu_quat_xyzw": np.full_like(tel.imu_quat_xyzw, np.nan),
                                  "gyro": np.full_like(tel.gyro, np.nan)}), robot)
    err_blind = blind.forces - truth["forces"]
    assert np.sqrt(np.mean((err_blind ** 2).sum(axis=-1))) > 2 * rms
