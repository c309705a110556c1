"""From a walk's estimate to the planner's footfalls (the bridge of issue item 2; no I/O).

In: an :class:`~pipeline.estimate.Estimate` of a logged walk. Out: the
:class:`~pipeline.gait.footfalls.WalkFootfalls` the planner costs its gaits over -- where
every foot stood at the start, then per step the leg and where its foot was planted, and the
body pose the robot was *commanded* to (before sag) at the start and at each lift.

The commanded pose is recovered from the sagged one by
:func:`pipeline.statics.sag.presag_pose` (thesis §2.2.2, eqs. 2.1-2.14).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pipeline.job.errors import RunInputError
from pipeline.statics.sag import presag_pose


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
