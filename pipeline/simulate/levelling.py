"""The levelling transient of the simulated sag-compensating gait (thesis §7.3-7.4; the model
and its costing: :mod:`pipeline.gait.sagcomp`).

In: the robot, the :class:`~pipeline.simulate.trajectory.Schedule` of the executed plan, the
springs, the commanded state of N samples and its fully compensated commanded poses (N, 7)
{W} and joint angles (N, J) rad (the chassis held at every sample). Out: the commanded poses
and joint angles (N, 7), (N, J) with the levelling lag of every lift applied
(:func:`lag_levelling`).

During a lift the position-controlled legs (no force control, §7.1.2) keep the commanded pose
of the lift's start while the foot unloads: the chassis sags as with brakes, the motors
carrying the load. Once the foot is off the ground (its target height above the ground h
passes h_free, the drop of the sagged chassis at that foot) they level the chassis: the
commanded pose moves from the start's to the compensated one in proportion to
lambda = (h - h_free) / (h_goal - h_free), reaching it as the foot reaches its lift height
h_goal; every leg follows by IK from that pose. Swings, plants and shifts stay held.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pipeline.gait.sagcomp import before_levelling_moves, standing_sag_m, unsag_batch
from pipeline.robot.ik import solve_ik
from pipeline.robot.model import Robot
from pipeline.simulate.trajectory import Schedule, slerp
from pipeline.statics.pose import pose_statics
from pipeline.statics.springs import Springs

MIN_LEVELLING_RISE_M = 1e-3
"""Smallest rise (m) over which a foot lifted barely past h_free is levelled."""


def _lift_starts(robot: Robot, schedule: Schedule, springs: Springs
                 ) -> tuple[list[int], np.ndarray, np.ndarray]:
    """(lift move indices K, their compensated start poses (K, 7), the release heights
    h_free (K,) m of their lifted feet)."""
    lifts = [k for k, tm in enumerate(schedule.moves)
             if tm.move.kind == "lift" and tm.move.leg is not None]
    starts = [schedule.moves[k].move.start for k in lifts]
    target = np.array([w.base_pose for w in starts])
    target[:, :3] += standing_sag_m(robot, schedule.initial, springs)
    lift0 = np.array([np.where(w.lift_m <= 0, 0.0, np.inf) for w in starts])
    pose, q, _ = unsag_batch(robot, target, np.array([w.contacts_world_m for w in starts]),
                             lift0, np.array([w.q_rad for w in starts]), springs)
    # the state before levelling at each lift's goal (the foot up, the start's pose kept)
    held = [dataclasses.replace(schedule.moves[k].move, start=dataclasses.replace(
        w, base_pose=pose[i], q_rad=q[i])) for i, (k, w) in enumerate(zip(lifts, starts,
                                                                            strict=True))]
    goals = [m.goal for m in before_levelling_moves(robot, held)]
    st = pose_statics(robot, np.array([w.base_pose for w in goals]),
                      np.array([w.q_rad for w in goals]), springs=springs,
                      lift_m=np.array([np.where(w.lift_m <= 0, 0.0, np.inf) for w in goals]),
                      at_sagged_pose=False)
    assert st.compliant is not None
    legs = np.array([m.leg for m in held]) - 1
    rows = np.arange(len(held))
    drop = (st.contact_world_m[rows, legs, 2]
            - st.compliant.contact_after_m[rows, legs, 2])
    return lifts, pose, np.maximum(drop, 0.0)


def lag_levelling(robot: Robot, schedule: Schedule, springs: Springs, contacts_world_m:
                  np.ndarray, ground_world_m: np.ndarray, move_index: np.ndarray,
                  pose_c: np.ndarray, q_c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The commanded poses (N, 7) and joint angles (N, J) of N samples with the levelling lag
    (module docstring); ``contacts_world_m`` (N, L, 3) m the IK targets, ``ground_world_m``
    (N, L) m the ground under every foot, ``move_index`` (N,) (-1 while still), ``pose_c``
    (N, 7) and ``q_c`` (N, J) the held compensation. Raises UnreachableError if a leg cannot
    reach its target from a lagged pose."""
    pose, q = pose_c.copy(), q_c.copy()
    if not any(tm.move.kind == "lift" for tm in schedule.moves):
        return pose, q
    lifts, start_pose, h_free = _lift_starts(robot, schedule, springs)
    lam = np.ones(len(pose_c))
    src = np.zeros((len(pose_c), 7))
    for i, k in enumerate(lifts):
        rows = move_index == k
        if not rows.any():
            continue
        leg = schedule.moves[k].move.leg
        assert leg is not None
        h_goal = float(schedule.moves[k].move.goal.lift_m[leg - 1])
        h = contacts_world_m[rows, leg - 1, 2] - ground_world_m[rows, leg - 1]
        rise = max(h_goal - h_free[i], MIN_LEVELLING_RISE_M)
        lam[rows] = np.clip((h - h_free[i]) / rise, 0.0, 1.0)
        src[rows] = start_pose[i]
    lag = lam < 1.0
    if not lag.any():
        return pose, q
    s = lam[lag]
    pose[lag, :3] = src[lag, :3] + s[:, None] * (pose_c[lag, :3] - src[lag, :3])
    pose[lag, 3:] = slerp(src[lag, 3:], pose_c[lag, 3:], s)
    q[lag] = solve_ik(robot, pose[lag], contacts_world_m[lag], q_c[lag])
    return pose, q
