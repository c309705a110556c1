"""From a walk's estimate to the planner's footfalls (the bridge of issue item 2; no I/O).

In: an :class:`~pipeline.estimate.Estimate` of a logged walk. Out: the
:class:`~pipeline.gait.footfalls.WalkFootfalls` the planner costs its gaits over -- where
every foot stood at the start, then per step the leg and where its foot was planted, and the
body pose the robot was *commanded* to (before sag) at the start and at each lift.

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

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from reports.errors import RunInputError


def compression_m(fz_n: np.ndarray, springs: Any) -> np.ndarray:
    """Vertical tire compression (L,) m of loads ``fz_n`` (L,) N (>= 0), per foot springs
    (:mod:`pipeline.statics.springs`: linear, or two-stage with k_zz2 above f_break)."""
    f = np.maximum(np.asarray(fz_n, float), 0.0)
    k1 = np.asarray(springs.k_zz_n_per_m, float)
    if springs.k_zz2_n_per_m is None:
        return f / k1
    fb = np.asarray(springs.f_break_n, float)
    k2 = np.asarray(springs.k_zz2_n_per_m, float)
    return np.where(f <= fb, f / k1, fb / k1 + (f - fb) / k2)


def presag_pose(base_pose: np.ndarray, contacts_world_m: np.ndarray, forces_n: np.ndarray,
                loaded: np.ndarray, springs: Any) -> np.ndarray:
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


def footfalls_from_estimate(est: Any, *, walk: str) -> Any:
    """The planner's :class:`WalkFootfalls` of a logged walk, from its estimate only.

    Initial pose: the commanded pose of the first valid sample with every foot loaded (else
    the first valid one); initial contacts: the estimate's (L, 3) world contact points at
    the start; per step the leg, the world plant point (3,) and the body pose at lift,
    raised by the same sag. Raises RunInputError when the walk has no step.
    """
    from pipeline.gait.footfalls import StepFootfall, WalkFootfalls

    if not est.steps:
        raise RunInputError(f"{walk}: no steps found (no foot was lifted and planted again); "
                            "check that the log holds a walk, or pass it as --calibration")
    valid = np.asarray(est.valid, bool)
    full = valid & np.asarray(est.in_contact, bool).all(axis=1)
    cand = np.flatnonzero(full) if full.any() else np.flatnonzero(valid)
    if cand.size == 0:
        raise RunInputError(f"{walk}: no valid sample to start the prediction from")
    i = int(cand[0])
    sagged = np.asarray(est.base_pose[i], float)
    contacts = np.asarray(est.initial_contacts_world_m, float)
    start = presag_pose(sagged, contacts, est.forces[i], est.in_contact[i], est.springs)
    lift_dz = start[2] - sagged[2]
    steps = []
    for s in est.steps:
        pose = np.asarray(s.base_pose_at_lift, float).copy()
        pose[2] += lift_dz
        steps.append(StepFootfall(leg=int(s.leg),
                                  contact_world_m=np.asarray(s.plant_contact_world_m, float),
                                  base_pose_before=pose))
    return WalkFootfalls(initial_base_pose=start, initial_contacts_world_m=contacts,
                         steps=tuple(steps))
