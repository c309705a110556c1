"""From a walk's estimate to the planner's footfalls (the bridge of issue item 2; no I/O).

In: an :class:`~pipeline.estimate.Estimate` of a logged walk. Out: the
:class:`~pipeline.gait.footfalls.WalkFootfalls` the planner costs its gaits over -- where
every foot stood at the start, then per step the leg, where its foot was planted, and the
body pose at the step's lift in two of the three names of :mod:`pipeline.gait.walkfootfalls`:
``base_pose_logged``, as measured (the estimate's ``base_pose``: the body after sag; the
estimate's ``EstimatedStep.base_pose_at_lift``), and ``base_pose_commanded``, the pose the
robot was commanded to, before sag.

The commanded pose is the estimate's kinematic pose before sag (``base_pose_presag``: the
body placed by the joint angles with rigid tires on the ground) at the sample: at the start
the first sample with every foot loaded, at each lift the sample where the lift begins, and
where its plant ends (``base_pose_commanded_at_plant``: the body may move during the swing). The
joints are rigid and all compliance is in the tires (thesis §2.2.2), so that is the pose the
joint angles command. Where it is not finite the commanded pose is recovered from the logged
one and the estimated forces by :func:`pipeline.statics.sag.presag_pose` (eqs. 2.1-2.14),
which raises and levels the body but leaves the tires' tangential give: on simulated walks
that leaves the body 3-4 % of each body shift (7 mm on a 0.2 m shift) off the commanded pose.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pipeline.job.errors import RunInputError
from pipeline.statics.sag import presag_pose


def footfalls_from_estimate(est: Any, *, walk: str) -> Any:
    """The planner's :class:`WalkFootfalls` of a logged walk, from its estimate only
    (module docstring). Initial pose: the commanded pose of the first valid sample with every
    foot loaded (else the first valid one); initial contacts: the estimate's (L, 3) world
    contact points at the start; per step the leg, the world plant point (3,) (NaN if the
    log never shows it planted), the logged and commanded body poses (7,) at its lift (the
    commanded one None where the lift sample has no valid estimate), the commanded pose where
    the plant ends (the body may move during the swing) and the stepping tire's largest
    clearance from the lift's start to the plant's (the estimate's ``lift_m``).
    Raises RunInputError when the walk has no step."""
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
    contacts = np.asarray(est.initial_contacts_world_m, float)
    start = commanded_pose(est, i, contacts)
    t = np.asarray(est.t, float)
    lift_t = {int(m.step): float(m.t_start) for m in est.moves if m.kind == "lift"}
    plant_t = {int(m.step): float(m.t_start) for m in est.moves if m.kind == "plant"}
    clearance = np.asarray(est.lift_m, float)
    steps = []
    for s in est.steps:
        logged = np.asarray(s.base_pose_at_lift, float)
        j = int(np.searchsorted(t, lift_t.get(int(s.step), np.nan)))
        commanded = at_plant = None
        if j < t.size and valid[j]:
            commanded = commanded_pose(est, j, _contacts_at(est, j))
        k = int(np.searchsorted(t, float(s.t_end), side="right")) - 1  # the plant's end
        if commanded is not None and 0 <= k < t.size and valid[k]:
            at_plant = commanded_pose(est, k, _contacts_at(est, k))
        d = int(np.searchsorted(t, plant_t.get(int(s.step), np.nan)))  # the plant's start
        swing = clearance[j:d + 1, s.leg - 1] if j < d < t.size else np.empty(0)
        h = float(np.nanmax(swing)) if np.isfinite(swing).any() else float("nan")
        steps.append(StepFootfall(leg=int(s.leg),
                                  contact_world_m=np.asarray(s.plant_contact_world_m, float),
                                  base_pose_logged=logged, base_pose_commanded=commanded,
                                  base_pose_commanded_at_plant=at_plant,
                                  lift_height_m=h if h > 0 else None))
    return WalkFootfalls(initial_base_pose=start, initial_contacts_world_m=contacts,
                         steps=tuple(steps))


def commanded_pose(est: Any, j: int, contacts_world_m: np.ndarray) -> np.ndarray:
    """The commanded body pose (7,) at valid sample ``j`` (module docstring): the kinematic
    pose before sag, else the logged pose un-sagged by :func:`presag_pose` with that
    sample's forces on ``contacts_world_m`` (L, 3) {W} m."""
    kin = np.asarray(est.base_pose_presag[j], float)
    if np.isfinite(kin).all():
        return kin
    return presag_pose(np.asarray(est.base_pose[j], float), contacts_world_m, est.forces[j],
                       est.in_contact[j], est.springs)


def _contacts_at(est: Any, j: int) -> np.ndarray:
    """The (L, 3) {W} contact points of sample ``j``: each loaded foot's footfall, from the
    estimate's steps (the start's contacts moved by every plant before ``j``)."""
    feet = np.asarray(est.initial_contacts_world_m, float).copy()
    t_j = float(est.t[j])
    for s in est.steps:
        if s.t_end <= t_j and np.isfinite(s.plant_contact_world_m).all():
            feet[s.leg - 1] = s.plant_contact_world_m
    return feet
