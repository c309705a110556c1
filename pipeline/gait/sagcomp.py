"""The sag-compensating gait (thesis §7.3-7.4): the planted legs hold the chassis at its
commanded height and attitude while the load moves between the feet.

In: a robot, a :class:`~pipeline.gait.skeleton.GaitPlan` and the tire
:class:`~pipeline.statics.springs.Springs`. Out: the compensated plan
(:func:`compensate_plan`): every waypoint's body pose replaced by the commanded (pre-sag)
pose whose pose after the spring-mass sag (§2.2.2) is the held pose, and its joint angles by
the IK of the unchanged footfalls from there, with the remaining mismatch (W,) (m or rad,
the larger). The held pose is the planned one (its attitude: level for the reference gait)
moved by the sag of the standing robot at the start (all feet down, about 37 mm at
4 kgf/mm): the robot stands, sagged, and from then on its planted legs cancel every further
sag, so the chassis keeps that height and attitude while a foot lifts and the load moves.

With the brakes closed (the thesis' experiments, and swaylab's costing with springs otherwise)
the joints hold their angles and the chassis sags as a foot lifts; compensating, the joints move
to cancel the sag, so they carry the load through different angles (the brakes open, §7.4).
The inversion is the fixed point of :func:`pipeline.statics.unsag.unsagged_pose`,
p <- p + (target - sagged(p)) on position and attitude, here over every waypoint at once (one
batched IK and spring-mass solve per iteration).

The levelling transient of a lift (:func:`before_levelling_plan`, :func:`worst_state_cost`).
ATHLETE has no closed-loop force control (§7.1.2): its position-controlled legs cannot take
over the lifted foot's load before it is gone; they level the chassis once it has sagged
("the rear leg has started to step, and one of the adjacent legs has saturated in the process
of leveling the chassis", §7.3), with the brakes open (§7.4), so the motors carry the state
in between. Of a lift, two states are costed: the foot unloaded with the planted legs still at
their angles of the lift's start (the chassis sagged and tilted as with brakes, from the held
pose) and the levelled goal; the move costs the worse. The thesis' own reading is the same:
from the braked walk's 104.6 % it concludes that legs correcting the sag "would" saturate.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.errors import UnreachableError
from pipeline.gait.evaluate import MoveCost, PlanCost
from pipeline.gait.skeleton import GaitPlan, Move, Waypoint
from pipeline.gait.slope import ik_with_reach
from pipeline.robot.ik import solve_ik
from pipeline.robot.model import Robot
from pipeline.statics.pose import pose_statics
from pipeline.statics.springs import Springs

ITERATIONS = 10
TOL = 1e-9


def unsag_batch(robot: Robot, target_pose: np.ndarray, contacts_world_m: np.ndarray,
                lift_m: np.ndarray, q_ref_rad: np.ndarray, springs: Springs,
                unreachable: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(commanded poses (N, 7), joint angles (N, J) rad, mismatch (N,)) whose poses after sag
    are ``target_pose`` (N, 7) {W}: footfalls (N, L, 3) m, tire heights (N, L) m (inf: in the
    air), IK reference (N, J) or (J,) (module docstring). Raises UnreachableError if an
    iterate cannot reach the footfalls, StaticsError if the springs cannot hold one; with
    ``unreachable`` (N,) bool given, a sample an iterate cannot reach is flagged there instead
    (its legs keep their last angles) and its mismatch stays large."""
    reach_flags = unreachable is not None
    if unreachable is None:
        unreachable = np.zeros(len(target_pose), bool)
    target = np.asarray(target_pose, float)
    rot_t = Rotation.from_quat(target[:, 3:])
    pose = target.copy()
    q = np.broadcast_to(np.asarray(q_ref_rad, float), (len(target), robot.n_joints)).copy()
    err = np.full(len(target), np.inf)
    for _ in range(ITERATIONS):
        q = solve_ik(robot, pose, contacts_world_m, q) if not reach_flags else q
        if reach_flags:
            q_new, bad = ik_with_reach(robot, pose, contacts_world_m, q[0])
            q = np.where(np.repeat(bad, robot.joints_per_leg, axis=1), q, q_new)
            unreachable |= bad.any(axis=1)
        used = pose_statics(robot, pose, q, springs=springs, lift_m=lift_m).base_pose_used
        d_rot = rot_t * Rotation.from_quat(used[:, 3:]).inv()
        err = np.maximum(np.abs(target[:, :3] - used[:, :3]).max(axis=1), d_rot.magnitude())
        err = np.where(unreachable, np.inf, err)
        if np.all((err < TOL) | unreachable):
            break
        pose = np.concatenate([pose[:, :3] + target[:, :3] - used[:, :3],
                               (d_rot * Rotation.from_quat(pose[:, 3:])).as_quat()], axis=1)
    return pose, q, err


def standing_sag_m(robot: Robot, waypoint: Waypoint, springs: Springs) -> np.ndarray:
    """(3,) m {W}: how far the body of the robot standing at ``waypoint`` (its planted feet
    loaded) sags on ``springs`` (the spring-mass solution, §2.2.2)."""
    lift = np.where(waypoint.lift_m <= 0, 0.0, np.inf)[None]
    sagged = pose_statics(robot, waypoint.base_pose, waypoint.q_rad[None], springs=springs,
                          lift_m=lift).base_pose_used[0]
    return np.asarray(sagged[:3] - waypoint.base_pose[:3])


def compensate_plan(robot: Robot, plan: GaitPlan, springs: Springs
                    ) -> tuple[GaitPlan, np.ndarray]:
    """(the sag-compensating plan of ``plan``, mismatch (W,) per waypoint: inf where a leg
    cannot reach its footfall from the compensated pose, the move cannot be held) (module
    docstring); the plan's kind gets the suffix ``+sagcomp``."""
    wps = plan.waypoints()
    target = np.array([w.base_pose for w in wps])
    target[:, :3] += standing_sag_m(robot, wps[0], springs)  # held where the robot sags to
    contacts = np.array([w.contacts_world_m for w in wps])
    lift = np.array([np.where(w.lift_m <= 0, 0.0, np.inf) for w in wps])
    q_ref = np.array([w.q_rad for w in wps])
    pose, q, err = unsag_batch(robot, target, contacts, lift, q_ref, springs,
                               unreachable=np.zeros(len(wps), bool))
    new = [Waypoint(base_pose=pose[i], q_rad=q[i], contacts_world_m=w.contacts_world_m,
                    lift_m=w.lift_m) for i, w in enumerate(wps)]
    moves = tuple(Move(index=m.index, step=m.step, kind=m.kind, leg=m.leg, start=new[i],
                       goal=new[i + 1]) for i, m in enumerate(plan.moves))
    return dataclasses.replace(plan, moves=moves, kind=f"{plan.kind}+sagcomp"), err


HELD_TOL = 1e-6
"""A waypoint whose compensated pose after sag misses the planned one by more (m or rad) is
not held."""


def mark_unheld(cost: PlanCost, mismatch: np.ndarray) -> PlanCost:
    """``cost`` with every move whose goal waypoint the compensation cannot hold (mismatch
    (W,) of :func:`compensate_plan` above ``HELD_TOL``: a leg beyond its reach) infeasible:
    the motion stops there (§7.3, Fig. 7.4)."""
    out = []
    for i, m in enumerate(cost.moves):
        if not m.infeasible and not mismatch[i + 1] <= HELD_TOL:
            m = dataclasses.replace(m, infeasible=True, max_ratio=float("nan"),
                                    mu_needed=float("nan"),
                                    reason="sag compensation: a leg cannot reach its footfall "
                                    "from the held chassis pose")
        out.append(m)
    return dataclasses.replace(cost, moves=tuple(out))


def before_levelling_moves(robot: Robot, moves: Sequence[Move]) -> tuple[Move, ...]:
    """``moves`` of a compensated plan (:func:`compensate_plan`) with the goal of every lift
    replaced by the state before the levelling (module docstring): the commanded pose and the
    planted legs' joint angles of the lift's start, the lifted leg at its goal target by the IK
    from that pose. The other moves are unchanged. Raises UnreachableError if a lifted leg
    cannot reach its target from the start pose."""
    out = list(moves)
    lifted = {i: m.leg for i, m in enumerate(out) if m.kind == "lift" and m.leg is not None}
    for leg in sorted(set(lifted.values())):
        rows = [i for i, g in lifted.items() if g == leg]
        pose = np.array([out[i].start.base_pose for i in rows])
        target = np.array([out[i].goal.contacts_world_m for i in rows])
        q = solve_ik(robot, pose, target, np.array([out[i].start.q_rad for i in rows]),
                     legs=(leg,))
        for k, i in enumerate(rows):
            m = out[i]
            goal = Waypoint(base_pose=m.start.base_pose, q_rad=q[k],
                            contacts_world_m=m.goal.contacts_world_m, lift_m=m.goal.lift_m)
            out[i] = dataclasses.replace(m, goal=goal)
    return tuple(out)


def before_levelling_plan(robot: Robot, comp: GaitPlan) -> GaitPlan:
    """The lift moves of ``comp`` (their indices kept), each ending before the levelling
    (:func:`before_levelling_moves`): what :func:`worst_state_cost` needs costed. A lift
    whose leg cannot reach its target from the lift's start pose is left out (the cost then
    calls it infeasible)."""
    lifts = [m for m in comp.moves if m.kind == "lift" and m.leg is not None]
    try:
        moves = before_levelling_moves(robot, lifts)
    except UnreachableError:
        kept: list[Move] = []
        for m in lifts:  # only after a failure: find the lifts that cannot be reached
            try:
                kept += before_levelling_moves(robot, [m])
            except UnreachableError:
                continue
        moves = tuple(kept)
    return dataclasses.replace(comp, moves=moves)


def worst_state_cost(held: PlanCost, before: PlanCost) -> PlanCost:
    """Per lift the worse of its held cost and its before-levelling cost (both of
    :func:`pipeline.gait.evaluate.evaluate_plan`, on the compensated plan and on its
    :func:`before_levelling_plan`, matched by move index); the other moves keep their held
    cost. An infeasible state (or a lift missing from ``before``) makes the lift infeasible.
    A lift's
    ``extra["sag_compensation"]`` records both peaks and which state the move's cost is
    (``"before_levelling"`` or ``"levelled"``)."""
    by_index = {m.index: m for m in before.moves}
    out = []
    for h in held.moves:
        b = by_index.get(h.index)
        if b is None:
            if h.kind == "lift" and not h.infeasible:
                h = dataclasses.replace(h, infeasible=True, max_ratio=float("nan"),
                                        mu_needed=float("nan"),
                                        reason="sag compensation: the lifted leg cannot "
                                        "reach its target from the lift's start pose")
            out.append(h)
            continue
        worse = b.infeasible or (not h.infeasible and b.max_ratio > h.max_ratio)
        pick: MoveCost = b if worse else h
        info = {"state": "before_levelling" if worse else "levelled",
                "levelled_max_ratio": h.max_ratio, "before_levelling_max_ratio": b.max_ratio}
        out.append(dataclasses.replace(pick, extra={**pick.extra, "sag_compensation": info}))
    return dataclasses.replace(held, moves=tuple(out),
                               lp_times_s=held.lp_times_s + before.lp_times_s)
