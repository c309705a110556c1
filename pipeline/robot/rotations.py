"""Validated conversions between base poses, quaternions and rotation matrices.

In: base poses (N, 7) as x y z qx qy qz qw (m; quaternion in ROS order), or rotation vectors.
Out: positions (N, 3) m and rotation matrices (N, 3, 3) mapping body-frame vectors into {W}.
Quaternion maths is scipy's :class:`~scipy.spatial.transform.Rotation`; this module only adds
the boundary checks (finite, non-zero norm) that give a typed error instead of a silent NaN.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.errors import InputValueError

QUAT_NORM_MIN = 1e-6


def check_base_pose(base_pose: np.ndarray, name: str = "base_pose") -> np.ndarray:
    """Return ``base_pose`` as a float64 (N, 7) array with unit quaternions.

    Accepts (7,) for one sample. Raises :class:`InputValueError` naming the first bad sample
    for a wrong shape, NaN/inf or a quaternion of norm below 1e-6.
    """
    arr = np.asarray(base_pose, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 7:
        raise InputValueError(f"{name} must have shape (N, 7) = x y z qx qy qz qw, got {arr.shape}")
    finite = np.isfinite(arr).all(axis=1)
    if not finite.all():
        i = int(np.flatnonzero(~finite)[0])
        raise InputValueError(f"{name} sample {i} contains NaN or inf: {arr[i].tolist()}")
    norms = np.linalg.norm(arr[:, 3:], axis=1)
    bad = norms < QUAT_NORM_MIN
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputValueError(
            f"{name} sample {i} has a zero-norm quaternion {arr[i, 3:].tolist()}; "
            "give qx qy qz qw of a rotation (identity is 0 0 0 1)"
        )
    out = arr.copy()
    out[:, 3:] /= norms[:, None]
    return out


def check_joint_angles(q_rad: np.ndarray, n_joints: int, joint_names: tuple[str, ...] | None = None,
                       name: str = "q") -> np.ndarray:
    """Return joint angles as a float64 (N, J) array; NaN/inf raise naming sample and joint."""
    arr = np.asarray(q_rad, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != n_joints:
        raise InputValueError(f"{name} must have shape (N, {n_joints}), got {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        i, j = (int(v) for v in np.argwhere(bad)[0])
        jn = joint_names[j] if joint_names else f"column {j}"
        raise InputValueError(
            f"{name} sample {i}, joint {jn} is {arr[i, j]}; angles must be finite rad"
        )
    return arr


def base_rotation(base_pose: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices {R} -> {W} of already-checked base poses (N, 7)."""
    return Rotation.from_quat(base_pose[:, 3:]).as_matrix()


def pose_from_rpy(xyz_m: np.ndarray, rpy_rad: np.ndarray) -> np.ndarray:
    """Base poses (N, 7) from positions (N, 3) m and roll-pitch-yaw (N, 3) rad (extrinsic xyz)."""
    xyz = np.atleast_2d(np.asarray(xyz_m, dtype=float))
    rpy = np.atleast_2d(np.asarray(rpy_rad, dtype=float))
    quat = Rotation.from_euler("xyz", rpy).as_quat()
    return np.concatenate([np.broadcast_to(xyz, (len(quat), 3)), quat], axis=1)


def rotation_matrices_about(axis: np.ndarray, angle_rad: np.ndarray) -> np.ndarray:
    """Rodrigues' formula, batched: rotations (..., 3, 3) by ``angle_rad`` (...) about unit
    ``axis`` (..., 3). The hot-path kernel of the batched kinematics (no library batches
    per-joint axis rotations over a (samples, legs) grid without building objects)."""
    c = np.cos(angle_rad)[..., None, None]
    s = np.sin(angle_rad)[..., None, None]
    x, y, z = axis[..., 0], axis[..., 1], axis[..., 2]
    zero = np.zeros_like(x)
    k = np.stack(
        [np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1), np.stack([-y, x, zero], -1)],
        -2,
    )
    kk = axis[..., :, None] * axis[..., None, :]
    eye = np.eye(3)
    return c * eye + s * k + (1.0 - c) * kk
