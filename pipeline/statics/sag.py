"""Tire compression and the commanded (pre-sag) body pose of a sagged pose (no I/O).

In: vertical loads (L,) N and per-foot springs; a sagged body pose (7,) ``x y z qx qy qz qw``
in {W} with its contact points (L, 3) {W} m and forces (L, 3) {W} N. Out: compressions (L,) m
and the commanded pose (7,).

Why "before sag": the estimate's ``base_pose`` is the sagged body (the tires compressed
under the load), while the planner's poses are commanded ones, which its spring-mass
evaluation then sags (thesis §2.2.2, eqs. 2.1-2.14). Handing it the sagged pose sags the body
twice (about 37 mm at 4 kgf/mm) and bends the knees further: on the sample reference walk
that alone raises the predicted step peaks by 6-8 points. The commanded pose is recovered
rigidly: each loaded foot's spring is compressed by ``delta_i = f_z,i / k_zz,i`` (linear
tire; two-stage above ``f_break``), a plane ``delta = a + b x + c y`` is fitted through the
compressions at the contact points, and the body is raised by the plane at its centre and
tilted back by its slope (small angles: the compressions are centimetres over metres).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.statics.springs import Springs


def compression_m(fz_n: np.ndarray, springs: Springs) -> np.ndarray:
    """Vertical tire compression (L,) m of loads ``fz_n`` (L,) N (>= 0), per foot springs:
    the inverse of :meth:`~pipeline.statics.springs.Springs.vertical_force` (linear, or
    two-stage with k_zz2 above f_break)."""
    f = np.maximum(np.asarray(fz_n, float), 0.0)
    k1 = np.asarray(springs.k_zz_n_per_m, float)
    d_break = springs.break_compression_m
    if springs.k_zz2_n_per_m is None or springs.f_break_n is None or d_break is None:
        return f / k1
    fb = np.asarray(springs.f_break_n, float)
    k2 = np.asarray(springs.k_zz2_n_per_m, float)
    return np.where(f <= fb, f / k1, d_break + (f - fb) / k2)


def presag_pose(base_pose: np.ndarray, contacts_world_m: np.ndarray, forces_n: np.ndarray,
                loaded: np.ndarray, springs: Springs) -> np.ndarray:
    """The commanded (pre-sag) body pose (7,) of a sagged pose (7,) (module docstring).

    ``contacts_world_m`` (L, 3) {W} m, ``forces_n`` (L, 3) ground on robot {W} N, ``loaded``
    (L,) bool. With fewer than three loaded feet the pose is returned unchanged.
    """
    pose = np.asarray(base_pose, float).copy()
    idx = np.flatnonzero(np.asarray(loaded, bool))
    if idx.size < 3:
        return pose
    d = compression_m(np.asarray(forces_n, float)[:, 2], springs)[idx]
    xy = np.asarray(contacts_world_m, float)[idx, :2] - pose[:2]
    a_mat = np.column_stack([np.ones(idx.size), xy])
    (a, b, c), *_ = np.linalg.lstsq(a_mat, d, rcond=None)
    pose[2] += a
    # the sagged body is lower where the tires compress more: the commanded body is tilted
    # back by the plane's slope (rotation vector about world x by +c, about y by -b)
    tilt = Rotation.from_rotvec([c, -b, 0.0])
    pose[3:] = (tilt * Rotation.from_quat(pose[3:])).as_quat()
    return pose
