"""The IMU's readings taken into the body frame {R}: its stamp gaps masked, its mounting given
or measured from the log.

In: the Telemetry's IMU attitude (N, 4) x y z w of the IMU frame in {W} and its gyro
(N, 3) rad/s in the IMU frame, on the joint clock t (N,) s; the wheel centres (N, L, 3) m
in {R} (the kinematics at the identity pose), which feet move (N, L) and the log's plane
tolerance (m). Out: :class:`MountedImu`: the attitude of {R} in {W} (N, 4) and the gyro in
{R} (N, 3) rad/s, NaN inside the IMU's gaps, and the mounting record of
``Estimate.imu_mounting`` (``rotvec_rad`` (3,) of the IMU frame in {R} or None, ``source``
``given`` / ``log`` / ``robot`` (the URDF's IMU link rotation alone) / ``none``, and once
refined ``sigma_rad`` and ``samples``).

Without a given mounting its tilt part is measured where the support is coplanar and at rest
(:func:`~pipeline.estimate.attitude.tilt_mounting`): first against the wheel-centre plane
(:func:`mounted_imu`, before the statics), then against the sagged body's up
(:func:`refined_mounting`, after them). A constant slope of the whole walk goes into it too.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.estimate.attitude import body_imu, tilt_mounting
from pipeline.estimate.noise import gap_mask
from pipeline.estimate.support import fit_plane
from pipeline.ingest.telemetry import Telemetry
from pipeline.robot.model import Robot

MOUNT_MIN_ROWS = 25
"""Samples of a coplanar, resting support needed to measure the IMU's tilt mounting."""
MIN_IMU_SAMPLES = 10
"""Samples with an IMU attitude below which the log is taken to have no IMU."""


@dataclass(frozen=True)
class MountedImu:
    """The IMU in {R}: ``quat_xyzw`` (N, 4) attitude of {R} in {W}, ``gyro_rad_s`` (N, 3) in
    {R} (NaN where there is no reading), ``mounting`` (``Estimate.imu_mounting``),
    ``has_imu``: at least ``MIN_IMU_SAMPLES`` samples with an attitude."""

    quat_xyzw: np.ndarray
    gyro_rad_s: np.ndarray
    mounting: dict[str, object]
    has_imu: bool


def imu_placement_base(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """The IMU link's frame in {R}: rotation (3, 3) and origin (3,) m, from the Pinocchio
    model (``robot.imu_link`` and ``robot.base_link`` are both welded to the root joint, so
    their relative placement is constant). Identity and zero when the IMU sits on the base
    link (ATHLETE)."""
    if not robot.imu_link or robot.imu_link == robot.base_link:
        return np.eye(3), np.zeros(3)
    model = robot.model
    imu = model.frames[model.getFrameId(robot.imu_link)].placement
    if robot.base_link and model.existFrame(robot.base_link):
        imu = model.frames[model.getFrameId(robot.base_link)].placement.actInv(imu)
    return np.array(imu.rotation, dtype=float), np.array(imu.translation, dtype=float)


def nominal_mounting_rotvec(robot: Robot) -> np.ndarray | None:
    """(3,) rotation vector (rad) of the IMU link's frame in {R} from the URDF, or None when
    it is the identity (the IMU frame is {R}'s; no rotation is applied)."""
    rot, _ = imu_placement_base(robot)
    if np.allclose(rot, np.eye(3), rtol=0.0, atol=1e-12):
        return None
    return np.asarray(Rotation.from_matrix(rot).as_rotvec(), dtype=float)


def imu_readings(telemetry: Telemetry, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The IMU attitude (N, 4) and gyro (N, 3) on the joint clock with NaN inside the IMU's
    stamp gaps (ingest interpolates across them: no reading)."""
    quat = np.array(telemetry.imu_quat_xyzw, dtype=float)
    gyro = np.array(telemetry.gyro, dtype=float)
    meta = telemetry.metadata
    topic = meta.topics.get("imu")
    gaps = [(g.start_s, g.end_s) for g in meta.gaps if g.topic == topic]
    inside = gap_mask(t, gaps, meta.imu_clock_offset_s or 0.0)
    quat[inside] = np.nan
    gyro[inside] = np.nan
    return quat, gyro


def imu_up_body(quat: np.ndarray) -> np.ndarray:
    """(N, 3) world up in {R} from the IMU attitude (N, 4) (NaN where there is none)."""
    out = np.full((len(quat), 3), np.nan)
    have = np.isfinite(quat).all(axis=1)
    if have.any():
        out[have] = Rotation.from_quat(quat[have]).inv().apply([0.0, 0.0, 1.0])
    return out


def mounted_imu(quat_imu: np.ndarray, gyro_imu: np.ndarray, given_rotvec_rad: np.ndarray | None,
                centres_m: np.ndarray, moving: np.ndarray, plane_tol_m: float,
                nominal_rotvec_rad: np.ndarray | None = None) -> MountedImu:
    """The IMU readings (N, 4), (N, 3) in {R}: with the ``given`` mounting (3,) rad, else
    with a first guess of its tilt from the samples where all feet rest with their wheel
    centres ``centres_m`` (N, L, 3) within ``plane_tol_m`` of one plane (the plane's normal
    is the body's up there), else (too few such samples) as they are. ``nominal_rotvec_rad``
    (3,): the IMU link's rotation in {R} from the URDF (:func:`nominal_mounting_rotvec`),
    applied before the tilt is measured (a given mounting is the whole rotation and replaces
    it); None: the IMU link is {R}."""
    mounting: dict[str, object] = {"rotvec_rad": None, "source": "none"}
    has_imu = bool(np.isfinite(quat_imu).all(axis=1).sum() >= MIN_IMU_SAMPLES)
    quat, gyro = quat_imu, gyro_imu
    if has_imu and given_rotvec_rad is not None:
        mount = np.asarray(given_rotvec_rad, dtype=float)
        quat, gyro = body_imu(quat, gyro, mount)
        mounting = {"rotvec_rad": mount.tolist(), "source": "given"}
    elif has_imu:  # first guess from resting coplanar stances (refined after the statics)
        nominal = Rotation.identity()
        if nominal_rotvec_rad is not None:
            nominal = Rotation.from_rotvec(np.asarray(nominal_rotvec_rad, dtype=float))
            quat, gyro = body_imu(quat, gyro, nominal.as_rotvec())
            mounting = {"rotvec_rad": nominal.as_rotvec().tolist(), "source": "robot"}
        n = len(centres_m)
        coef, ok6 = fit_plane(centres_m, np.ones(centres_m.shape[:2], dtype=bool))
        a6, b6 = coef[:, 0], coef[:, 1]
        normal6 = np.stack([-a6, -b6, np.ones(n)], axis=1)
        flat6 = np.abs(centres_m[..., 2] - a6[:, None] * centres_m[..., 0] - b6[:, None]
                       * centres_m[..., 1] - coef[:, 2:3]).max(axis=1) <= plane_tol_m
        rows6 = ok6 & flat6 & ~moving.any(axis=1) & np.isfinite(quat).all(axis=1)
        if rows6.sum() >= MOUNT_MIN_ROWS:
            mount, _ = tilt_mounting(imu_up_body(quat[rows6]), normal6[rows6])
            quat, gyro = body_imu(quat, gyro, mount)
            total = (Rotation.from_rotvec(mount) * nominal).as_rotvec() \
                if nominal_rotvec_rad is not None else mount
            mounting = {"rotvec_rad": np.asarray(total).tolist(), "source": "log"}
    return MountedImu(quat_xyzw=quat, gyro_rad_s=gyro, mounting=mounting, has_imu=has_imu)


def refined_mounting(imu: MountedImu, base_pose: np.ndarray, valid: np.ndarray,
                     residual_m: np.ndarray, support: np.ndarray, moving: np.ndarray,
                     plane_tol_m: float) -> MountedImu:
    """A mounting measured from the log refined on the sagged, coplanar stances: the valid
    samples with at least four feet ``support`` (N, L) on a plane (``residual_m`` (N,)
    within ``plane_tol_m``), no foot ``moving`` (N, L) and an IMU reading, the body's up
    taken from the sagged ``base_pose`` (N, 7) {W}. A given (or no) mounting is kept."""
    if not (imu.has_imu and imu.mounting["source"] == "log"):
        return imu
    quat = imu.quat_xyzw
    rest = (valid & (residual_m <= plane_tol_m) & (support.sum(axis=1) >= 4)
            & ~moving.any(axis=1) & np.isfinite(quat).all(axis=1))
    if rest.sum() < MOUNT_MIN_ROWS:
        return imu
    up_sag = Rotation.from_quat(base_pose[rest, 3:]).inv().apply([0.0, 0.0, 1.0])
    extra, sigma = tilt_mounting(imu_up_body(quat[rest]), up_sag)
    quat, gyro = body_imu(quat, imu.gyro_rad_s, extra)
    total = Rotation.from_rotvec(extra) * Rotation.from_rotvec(
        np.asarray(imu.mounting["rotvec_rad"], dtype=float))
    mounting: dict[str, object] = {"rotvec_rad": total.as_rotvec().tolist(), "source": "log",
                                   "sigma_rad": sigma, "samples": int(rest.sum())}
    return replace(imu, quat_xyzw=quat, gyro_rad_s=gyro, mounting=mounting)
