"""IMU attitude, Kalman-filtered and RTS-smoothed with the gyro: the kinematics' cross-check.

In: sample times t (N,) s, the IMU attitude quaternions of {R} in {W} (N, 4) x y z w and the
gyro rates (N, 3) rad/s in {R} (resampled onto the joint clock by ingest; NaN where absent),
and the kinematic yaw (N,) rad from leg odometry (NaN where unknown). Out: :class:`Attitude`:
smoothed roll, pitch, yaw (N,) rad, the gyro bias (3,) rad/s (its z component is the yaw
drift), and the smoothed 1-sigma tilt uncertainty (N,) rad.

Model (filterpy ``KalmanFilter.batch_filter`` + ``rts_smoother``), on blocks of
``BLOCK_S`` (the IMU samples of a block averaged): state x = (phi, theta, psi, b_x, b_y,
b_z, delta) -- roll, pitch, yaw (ZYX Euler) of the body, the gyro bias and the offset of the
IMU's reported yaw from the true one. The Euler rates are W(phi, theta) (omega - b) with
W evaluated at the measured attitude, so the gyro's known part is integrated outside the
filter: x = x' + g with g_{k+1} = g_k + W_k omega_k dt, and the filter runs on x' with
x'_{k+1} = x'_k - W_k b dt, delta_{k+1} = delta_k + b_z dt (a drifting gyro drifts the
reported heading), which is linear without a control input, as the RTS smoother needs.
Measurements: the IMU's roll, pitch and yaw (= psi + delta) and the odometry's yaw (psi):
the two yaws together make the drift observable. Noise levels come from the data (the
sample-to-sample scatter of the attitude and of the gyro). Updates use filterpy's Joseph
form; covariances are symmetrised and checked positive definite (eigenvalues > 0).

The IMU's own frame: :func:`body_imu` takes its attitude and rates into {R} with its mounting
rotation M (R_imu = R_body M; the springs file's ``[imu]`` table, what calibration's imu mode
fits), and :func:`tilt_mounting` measures M's tilt from samples where the body's up direction
is known from the kinematics (the estimator's resting, coplanar stances).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy.spatial.transform import Rotation

BLOCK_S = 0.4
"""Filter step: the IMU is averaged over blocks of this length, s (the gyro is integrated at
the sample rate outside the filter, so the blocks only set how fast the bias can wander)."""
KIN_YAW_SIGMA_RAD = 1e-3
"""Noise assumed on the odometry's yaw (mm-level footfalls over a 3 m support)."""
BIAS_WALK_RAD_S = 1e-6
"""Random walk of the gyro bias per sqrt(s), rad/s."""


@dataclass(frozen=True)
class Attitude:
    """roll_rad, pitch_rad, yaw_rad (N,) smoothed; tilt_sigma_rad (N,) 1-sigma of the tilt;
    gyro_bias_rad_s (3,); min_eigenvalue: smallest eigenvalue of all smoothed covariances."""

    roll_rad: np.ndarray
    pitch_rad: np.ndarray
    yaw_rad: np.ndarray
    tilt_sigma_rad: np.ndarray
    gyro_bias_rad_s: np.ndarray
    min_eigenvalue: float

    def quaternions(self) -> np.ndarray:
        """(N, 4) x y z w of the smoothed attitude."""
        return Rotation.from_euler("ZYX", np.stack([self.yaw_rad, self.pitch_rad,
                                                    self.roll_rad], axis=1)).as_quat()


def _euler_rate_matrix(roll: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """(M, 3, 3) W with (roll, pitch, yaw)' = W omega_body (ZYX Euler)."""
    sr, cr = np.sin(roll), np.cos(roll)
    tp, cp = np.tan(pitch), np.cos(pitch)
    w = np.zeros((len(roll), 3, 3))
    w[:, 0, 0] = 1.0
    w[:, 0, 1], w[:, 0, 2] = sr * tp, cr * tp
    w[:, 1, 1], w[:, 1, 2] = cr, -sr
    w[:, 2, 1], w[:, 2, 2] = sr / cp, cr / cp
    return w


def _scatter(x: np.ndarray) -> np.ndarray:
    """Per-column white-noise std from successive differences (robust MAD)."""
    d = np.diff(x, axis=0)
    d = d[np.isfinite(d).all(axis=1)]
    if len(d) < 3:
        return np.full(x.shape[1], 1e-3)
    return 1.4826 * np.median(np.abs(d - np.median(d, axis=0)), axis=0) / np.sqrt(2.0)


def _model(w_blocks: np.ndarray, dt_blocks_s: np.ndarray, sigma_gyro_rad_s: float,
           dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The filter's model per block (module docstring): transitions F (B, 7, 7) with
    x'_{k+1} = x'_k - W_k b dt and delta_{k+1} = delta_k + b_z dt from the Euler-rate
    matrices W (B, 3, 3) and block lengths dt (B,) s; process noise Q (B, 7, 7) from the
    gyro's scatter ``sigma_gyro_rad_s`` at the sample interval ``dt_s`` and the bias walk;
    measurement matrix H (4, 7): roll, pitch, the IMU's yaw psi + delta, the odometry's psi."""
    nb = len(dt_blocks_s)
    fs = np.broadcast_to(np.eye(7), (nb, 7, 7)).copy()
    fs[:, 0:3, 3:6] = -w_blocks * dt_blocks_s[:, None, None]
    fs[:, 6, 5] = dt_blocks_s
    q_att = sigma_gyro_rad_s ** 2 * dt_s * dt_blocks_s
    qs = np.zeros((nb, 7, 7))
    qs[:, [0, 1, 2], [0, 1, 2]] = q_att[:, None]
    qs[:, [3, 4, 5], [3, 4, 5]] = (BIAS_WALK_RAD_S ** 2 * dt_blocks_s)[:, None]
    qs[:, 6, 6] = 1e-14
    h = np.zeros((4, 7))
    h[0, 0] = h[1, 1] = h[2, 2] = h[2, 6] = h[3, 2] = 1.0
    return fs, qs, h


def smooth_attitude(t_s: np.ndarray, quat_xyzw: np.ndarray, gyro_rad_s: np.ndarray,
                    yaw_kin_rad: np.ndarray) -> Attitude | None:
    """The smoothed attitude (module docstring); None when the IMU has too few samples."""
    n = len(t_s)
    have = np.isfinite(quat_xyzw).all(axis=1) & np.isfinite(gyro_rad_s).all(axis=1)
    if have.sum() < 10:
        return None
    dt_s = float(np.median(np.diff(t_s)))
    per = max(1, round(BLOCK_S / dt_s))
    nb = (n + per - 1) // per
    eul = np.full((n, 3), np.nan)
    eul[have] = Rotation.from_quat(quat_xyzw[have]).as_euler("ZYX")[:, ::-1]  # roll pitch yaw
    eul[have, 2] = np.unwrap(eul[have, 2])
    kin = np.array(yaw_kin_rad, dtype=float)
    fin = np.isfinite(kin)
    kin[fin] = np.unwrap(kin[fin])
    # keep the odometry yaw on the IMU's branch of 2 pi
    if fin.any() and have.any():
        off = np.nanmedian(eul[have & fin, 2] - kin[have & fin]) if (have & fin).any() else 0.0
        kin[fin] += 2 * np.pi * np.round(off / (2 * np.pi))
    sig_att = np.maximum(_scatter(eul[have]), 1e-6)
    sig_gyro = float(np.maximum(_scatter(gyro_rad_s[have]).mean(), 1e-7))
    pad = nb * per - n

    def blocks(x: np.ndarray) -> np.ndarray:
        xp = np.concatenate([x, np.full((pad, *x.shape[1:]), np.nan)]) if pad else x
        with warnings.catch_warnings():  # all-NaN blocks (no IMU there) give NaN, on purpose
            warnings.simplefilter("ignore", RuntimeWarning)
            out: np.ndarray = np.nanmean(xp.reshape((nb, per, *x.shape[1:])), axis=1)
            return out

    # the gyro's known part, integrated at the sample rate: G(t) = int W (omega) dt
    fill = eul.copy()
    good = np.flatnonzero(have)
    for c in range(3):  # attitude for W where the IMU is absent: nearest known
        fill[:, c] = np.interp(np.arange(n), good, eul[good, c])
    rate = np.einsum("nij,nj->ni", _euler_rate_matrix(fill[:, 0], fill[:, 1]),
                     np.where(have[:, None], gyro_rad_s, 0.0))
    g_s = np.vstack([np.zeros(3), np.cumsum(0.5 * (rate[1:] + rate[:-1])
                                            * np.diff(t_s)[:, None], axis=0)])
    tb = blocks(t_s[:, None])[:, 0]
    zb = blocks(np.where(have[:, None], eul - g_s, np.nan))
    kb = blocks((kin - g_s[:, 2])[:, None])[:, 0]
    wb = _euler_rate_matrix(blocks(fill[:, 0:1])[:, 0], blocks(fill[:, 1:2])[:, 0])
    cnt = blocks(have[:, None].astype(float))[:, 0] * per
    dtb = np.diff(tb, append=tb[-1] + (tb[-1] - tb[-2] if nb > 1 else BLOCK_S))
    ok_z = np.isfinite(zb).all(axis=1)
    fs, qs, h = _model(wb, dtb, sig_gyro, dt_s)
    zs = np.zeros((nb, 4))
    zs[:, :3] = np.where(ok_z[:, None], zb, 0.0)
    zs[:, 3] = np.where(np.isfinite(kb), kb, 0.0)
    rs = np.zeros((nb, 4, 4))
    var_att = sig_att ** 2 / np.maximum(cnt, 1.0)[:, None]
    rs[:, [0, 1, 2], [0, 1, 2]] = np.where(ok_z[:, None], var_att, 1e12)
    rs[:, 3, 3] = np.where(np.isfinite(kb), KIN_YAW_SIGMA_RAD ** 2, 1e12)
    kf = KalmanFilter(dim_x=7, dim_z=4)
    first = int(np.flatnonzero(ok_z)[0])
    kf.x = np.zeros(7)
    kf.x[:3] = zs[first, :3]
    if np.isfinite(kb[first]):
        kf.x[2] = zs[first, 3]
        kf.x[6] = zs[first, 2] - zs[first, 3]
    kf.P = np.diag([1e-4, 1e-4, 1e-2, 1e-6, 1e-6, 1e-6, 1e-2])
    kf.H = h
    xs, ps, _, _ = kf.batch_filter(list(zs), Fs=list(fs), Qs=list(qs), Hs=[h] * nb, Rs=list(rs))
    xs, ps, _, _ = kf.rts_smoother(xs, ps, Fs=list(fs), Qs=list(qs))
    ps = 0.5 * (ps + ps.transpose(0, 2, 1))
    min_eig = float(np.linalg.eigvalsh(ps).min())
    tilt_sig = np.sqrt(np.maximum(ps[:, 0, 0] + ps[:, 1, 1], 0.0))
    out = [np.interp(t_s, tb, xs[:, c]) + g_s[:, c] for c in range(3)]
    return Attitude(roll_rad=out[0], pitch_rad=out[1], yaw_rad=out[2],
                    tilt_sigma_rad=np.interp(t_s, tb, tilt_sig),
                    gyro_bias_rad_s=xs[len(xs) // 2, 3:6].copy(), min_eigenvalue=min_eig)


def tilt_angle_between(quat_a_xyzw: np.ndarray, quat_b_xyzw: np.ndarray) -> np.ndarray:
    """(N,) angle between the body z axes of two attitude sequences (N, 4), rad."""
    za = Rotation.from_quat(quat_a_xyzw).apply([0.0, 0.0, 1.0])
    zb = Rotation.from_quat(quat_b_xyzw).apply([0.0, 0.0, 1.0])
    return np.arccos(np.clip((za * zb).sum(axis=1), -1.0, 1.0))


def body_imu(quat_imu_xyzw: np.ndarray, gyro_imu_rad_s: np.ndarray,
             mounting_rotvec_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The IMU's attitude (N, 4) and rates (N, 3) moved from its own frame to {R}.

    The IMU frame sits in {R} at the mounting rotation M = exp([m]x) (``mounting_rotvec_rad``
    (3,), what ``swaylab calibrate --mode imu`` fits, or :func:`tilt_mounting`): it reports
    R_imu = R_body M, so R_body = R_imu M^-1 and omega_body = M omega_imu. NaN rows stay NaN.
    """
    m = Rotation.from_rotvec(np.asarray(mounting_rotvec_rad, dtype=float))
    quat = np.array(quat_imu_xyzw, dtype=float)
    gyro = np.array(gyro_imu_rad_s, dtype=float)
    have = np.isfinite(quat).all(axis=1)
    if have.any():
        quat[have] = (Rotation.from_quat(quat[have]) * m.inv()).as_quat()
    ok = np.isfinite(gyro).all(axis=1)
    if ok.any():
        gyro[ok] = m.apply(gyro[ok])
    return quat, gyro


def tilt_mounting(up_imu: np.ndarray, up_body: np.ndarray) -> tuple[np.ndarray, float]:
    """The tilt part of the IMU mounting from samples where the body's up direction is
    known: ``up_imu`` (M, 3) world up in the IMU frame (from its attitude), ``up_body``
    (M, 3) world up in {R} (the support plane's normal, or the sagged pose's). With
    u_imu = M^T n_body, the mean directions give M as the smallest rotation taking the mean
    u_imu to the mean n_body (its yaw about the up axis is not observable from the tilt: it
    goes into the heading). Returns the rotation vector (3,) rad and its 1-sigma (rad) from
    the scatter of the per-sample angles."""
    u = up_imu / np.linalg.norm(up_imu, axis=1, keepdims=True)
    n = up_body / np.linalg.norm(up_body, axis=1, keepdims=True)
    ub, nb = u.mean(axis=0), n.mean(axis=0)
    ub, nb = ub / np.linalg.norm(ub), nb / np.linalg.norm(nb)
    axis = np.cross(ub, nb)
    s = float(np.linalg.norm(axis))
    angle = float(np.arctan2(s, float(ub @ nb)))
    rotvec = axis / s * angle if s > 1e-15 else np.zeros(3)
    d = np.cross(u, n)  # per-sample small tilt differences
    sigma = float(np.sqrt(np.mean(np.sum((d - d.mean(axis=0)) ** 2, axis=1)) / max(len(u), 1)))
    return rotvec, sigma
