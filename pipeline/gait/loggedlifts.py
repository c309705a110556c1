"""Each step's cost at its body pose from the log, beside the measured torques (thesis §2.2).

In: a robot (with payload), the reference plan over a walk's footfalls (its lift waypoints:
the stepping foot ``lift_height_m`` above its old footfall), the walk
(:class:`~pipeline.gait.walkfootfalls.WalkFootfalls`: per step a commanded or logged body
pose (7,) [x y z qx qy qz qw] in {W}) and the springs (None: rigid). Out: per step a row
{step, leg, max_tau_ratio, critical_joint, infeasible, reason} (:func:`logged_lift_costs`).

The steps posed by a commanded pose (or, without springs, by the logged pose) are solved in
one batch: one IK call (joint angles to the lift waypoint's contacts) and one
:func:`~pipeline.statics.pose.pose_statics` over all of them (per-pose maths: the numbers of
one call a step). Should either raise for one step (a target out of reach, fewer than three
loaded feet), the steps are solved one by one so that only that step carries the error. The
steps posed by a logged pose with springs are unsagged one by one
(:func:`~pipeline.statics.unsag.unsagged_pose`, an iteration per pose).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pipeline.errors import SwaylabError
from pipeline.gait.skeleton import GaitPlan, Move
from pipeline.gait.walkfootfalls import StepFootfall, WalkFootfalls
from pipeline.robot.ik import solve_ik
from pipeline.robot.model import Robot
from pipeline.statics.pose import PoseStatics, pose_statics
from pipeline.statics.springs import Springs
from pipeline.statics.unsag import unsagged_pose

TIPS = "the spring-mass solution tips or loads the lifted foot"


def _statics(robot: Robot, pose: np.ndarray, q: np.ndarray, loaded: np.ndarray,
             springs: Springs | None) -> PoseStatics:
    """Statics of N poses (N, 7), angles (N, J), loaded (N, L): pseudo-inverse or springs."""
    if springs is None:
        return pose_statics(robot, pose, q, loaded=loaded)
    return pose_statics(robot, pose, q, springs=springs, loaded=loaded,
                        lift_m=np.where(loaded, 0.0, np.inf), on_failure="flag")


def _fill(row: dict[str, Any], robot: Robot, ps: PoseStatics, i: int, springs: bool) -> None:
    """Row of pose ``i`` of ``ps``."""
    if springs:
        row["base_pose_sagged"] = ps.base_pose_used[i]
    if bool(ps.ok[i]):
        row.update(max_tau_ratio=float(ps.max_ratio[i]), infeasible=False,
                   critical_joint=robot.joint_names[int(ps.critical_joint[i])])
    else:
        row["reason"] = TIPS


def _one(robot: Robot, st: StepFootfall, lift: Move, springs: Springs | None,
         row: dict[str, Any]) -> None:
    """Row of one step (module docstring), its error as the reason."""
    loaded = lift.goal.lift_m <= 0
    contacts = lift.goal.contacts_world_m
    try:
        if st.base_pose_commanded is not None or springs is None:
            given = st.base_pose_commanded if st.base_pose_commanded is not None \
                else st.base_pose_logged
            pose = np.asarray(given, dtype=float)
            q = solve_ik(robot, pose, contacts[None], lift.goal.q_rad)
        else:
            pose, q1, err = unsagged_pose(robot, np.asarray(st.base_pose_logged, float),
                                          contacts, np.where(loaded, 0.0, np.inf),
                                          lift.goal.q_rad, springs)
            q = q1[None]
            row["unsag_mismatch"] = err
        ps = _statics(robot, pose, q, loaded[None], springs)
    except SwaylabError as err:
        row["reason"] = str(err)
        return
    _fill(row, robot, ps, 0, springs is not None)


def logged_lift_costs(robot: Robot, ref: GaitPlan, walk: WalkFootfalls,
                      springs: Springs | None, batched: bool = True
                      ) -> tuple[dict[str, Any], ...] | None:
    """The cost of every step at its body pose from the log with the stepping foot at the
    reference plan's lift waypoint (``lift_height_m`` above its old footfall): per step
    {step, leg, max_tau_ratio, critical_joint, infeasible, reason}. The pose: the step's
    ``base_pose_commanded`` if given, else the commanded pose whose pose after sag is its
    ``base_pose_logged`` (:func:`~pipeline.statics.unsag.unsagged_pose`; row key
    ``unsag_mismatch``). Without springs: zero-interaction forces at that pose, joint angles
    by IK to the footfalls; with springs, costed like the reference approach (spring-mass
    forces and torques after sag; the model's pose after sag as ``base_pose_sagged``). A step
    the reference plan does not hold (not predicted) is infeasible with that reason. None
    unless every step has a pose from the log. ``robot`` with payload. ``batched`` False:
    one step at a time (the reference of the batch, module docstring)."""
    if not walk.steps or any(st.base_pose_commanded is None and st.base_pose_logged is None
                             for st in walk.steps):
        return None
    lifts = {m.step: m for m in ref.moves if m.kind == "lift"}
    rows: list[dict[str, Any]] = []
    batch: list[int] = []
    for k, st in enumerate(walk.steps, start=1):
        row: dict[str, Any] = {"step": k, "leg": st.leg, "max_tau_ratio": float("nan"),
                               "critical_joint": None, "infeasible": True, "reason": ""}
        rows.append(row)
        lift = lifts.get(k)
        if lift is None:
            row["reason"] = "step not predicted"
        elif batched and (st.base_pose_commanded is not None or springs is None):
            batch.append(k)
        else:
            _one(robot, st, lift, springs, row)
    if not batch:
        return tuple(rows)
    steps = [walk.steps[k - 1] for k in batch]
    goals = [lifts[k].goal for k in batch]
    pose = np.array([st.base_pose_commanded if st.base_pose_commanded is not None
                     else st.base_pose_logged for st in steps], dtype=float)
    loaded = np.array([g.lift_m <= 0 for g in goals])
    try:
        q = solve_ik(robot, pose, np.array([g.contacts_world_m for g in goals]),
                     np.array([g.q_rad for g in goals]))
        ps = _statics(robot, pose, q, loaded, springs)
    except SwaylabError:  # one step's error: each step alone, the error on its row
        for k in batch:
            _one(robot, walk.steps[k - 1], lifts[k], springs, rows[k - 1])
        return tuple(rows)
    for i, k in enumerate(batch):
        _fill(rows[k - 1], robot, ps, i, springs is not None)
    return tuple(rows)
