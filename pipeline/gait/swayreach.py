"""Sway poses a leg cannot reach (thesis §4.6 on a slope, §7.5.4): the IK fallback and back-off.

In: the waypoints of an assembled sway plan (body poses (W, 7) {W}, contact targets (W, L, 3)
m {W}, reference joint angles (W, J) rad), or masks (W, L) of the legs that cannot reach their
targets there. Out: joint angles with those legs flagged (:func:`reach_waypoints`), the steps
whose optimal pose must fall back to the reference pose (:func:`steps_to_back_off`), the
optimum so backed off (:func:`backed_off`) and the moves a repair must leave to the slope
report (:func:`moves_at_unreachable`).

Each step optimum satisfies its own constraints (reach, limits) at the lift waypoint only; on
a slope the other waypoints of the step, carried with the body to the optimal pose, can lie
beyond a leg's reach where the reference pose reaches them. Such a step keeps its reference
pose (as :func:`~pipeline.gait.sway.repair_sway_plan` does for a move it cannot execute).
Where the reference pose itself cannot reach (the reference plan on the slope flags it,
:func:`~pipeline.gait.slope.place_on_slope`), the waypoint keeps that leg at its reference
angles and the move is reported infeasible with the reference's reason
(:mod:`pipeline.gait.slopereport`).

Mask rows follow :func:`~pipeline.gait.sway.assemble_sway_plan`'s waypoints: four per step
(lift pose, lifted, dropped, planted; row 4k + j belongs to step k + 1) and the final pose;
row i is the goal of move i.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from pipeline.gait.slope import ik_with_reach
from pipeline.robot.ik import solve_ik_reachable
from pipeline.robot.model import Robot

if TYPE_CHECKING:
    from pipeline.gait.sway import StepOptimum


def reach_waypoints(robot: Robot, poses: np.ndarray, contacts_world_m: np.ndarray,
                    q_ref_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (W, J) rad at body poses (W, 7) for targets (W, L, 3) and the mask (W, L)
    of legs that cannot reach theirs (:func:`~pipeline.gait.slope.ik_with_reach`); those keep
    their ``q_ref_rad`` (W, J) angles, the waypoints where every leg reaches are solved again
    from their own reference angles (the branch :func:`~pipeline.robot.ik.solve_ik` picks on
    the fast path; :func:`solve_ik_reachable`, so a waypoint it does not reach keeps the
    angles found here)."""
    q, bad = ik_with_reach(robot, poses, contacts_world_m, q_ref_rad[0])
    rows = np.flatnonzero(~bad.any(axis=1))
    if len(rows):
        q_own, ok = solve_ik_reachable(robot, poses[rows], contacts_world_m[rows],
                                       q_ref_rad[rows])
        q[rows[ok]] = q_own[ok]
    for i, li in zip(*np.nonzero(bad), strict=True):
        sl = robot.leg_slice(int(li) + 1)
        q[i, sl] = q_ref_rad[i, sl]
    return q, bad


def steps_to_back_off(unreachable: np.ndarray, unreachable_ref: np.ndarray) -> dict[int, list[int]]:
    """1-based step -> legs (1-based) that the step's optimal pose cannot reach at one of its
    four waypoints where its reference pose can (masks (W, L) of the sway plan and of the
    reference poses, module docstring)."""
    new = np.asarray(unreachable, bool) & ~np.asarray(unreachable_ref, bool)
    n_steps = (len(new) - 1) // 4
    out: dict[int, list[int]] = {}
    for k in range(n_steps):
        legs = np.flatnonzero(new[4 * k:4 * k + 4].any(axis=0))
        if len(legs):
            out[k + 1] = (legs + 1).tolist()
    return out


def backed_off(o: StepOptimum, legs: list[int]) -> StepOptimum:
    """Optimum ``o`` moved back to its reference pose (zero offset, the reference's cost)
    because leg(s) ``legs`` cannot reach their targets at the optimal pose."""
    return dataclasses.replace(
        o, offset=np.zeros_like(o.offset), cost_opt=float(o.cost_ref), status="backed_off",
        reason=(o.reason + "; " if o.reason else "") + f"leg(s) {legs} cannot reach their "
        "targets at the optimal pose: the reference pose kept")


def moves_at_unreachable(unreachable: np.ndarray) -> set[int]:
    """Indices of moves that start or end at a waypoint where a leg cannot reach its target
    (mask (W, L), row i the goal of move i): not executable at any pose the repair can try."""
    rows = np.flatnonzero(np.asarray(unreachable, bool).any(axis=1))
    return {int(i) for i in rows} | {int(i) + 1 for i in rows if i + 1 < len(unreachable)}
