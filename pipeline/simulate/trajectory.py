"""Executing a gait plan: moves -> a timed schedule -> commanded pose, feet and joints.

In: a :class:`~pipeline.gait.skeleton.GaitPlan` (or the calibration routine, which is one),
the move durations of a :class:`~pipeline.simulate.config.SimulationConfig`, a
:class:`~pipeline.robot.model.Robot` and sample times (s since the run start).
Out: a :class:`Schedule` (each move's start and end time, the still windows) and a
:class:`Commanded` state per sample: base pose (N, 7) in {W}, contact-point targets (N, L, 3)
in {W}, m, and joint angles (N, J) rad from inverse kinematics.

Each move runs from its start to its goal waypoint with a minimum-jerk profile
s(u) = 10u^3 - 15u^4 + 6u^5 (zero velocity and acceleration at both ends): the base position
and every contact target are interpolated linearly in s, the base attitude by slerp, the
IK reference angles linearly (so the IK follows the plan's own branch choice at every
waypoint). So a body shift moves the body with the feet fixed and a lift,
swing or plant moves one foot (planted feet have equal start and goal). The robot holds still
for ``hold_s`` after every move and for ``initial_hold_s`` / ``final_hold_s`` around the run.
Joint angles come from :func:`pipeline.robot.ik.solve_ik` at every sample (batched).
Uneven ground: the ground under foot i at a waypoint is its contact target's height minus its
lift height (``contacts_world_m[i, 2] - lift_m[i]``, 0 on the flat ground of our planners),
interpolated like the contacts; a planted foot on a footfall 20 mm up has lift 0 there.
Joint limits are hard, as on the robot: where a plan's interpolated path pushes a joint past
its limit by at most ``MAX_LIMIT_OVERRUN_RAD`` (an optimiser that keeps a joint exactly at its
bound at two waypoints bulges past it in between), the joint stops at the limit and the foot
lands slightly off its target (mm); ``Commanded.limit_overrun_rad`` records by how
much. A larger overrun is an unexecutable plan and raises PlanExecutionError.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from pipeline.errors import UnreachableError
from pipeline.gait.skeleton import GaitPlan, Move, Waypoint
from pipeline.robot.ik import solve_ik
from pipeline.robot.model import Robot
from pipeline.simulate.config import SimulationConfig
from pipeline.simulate.errors import PlanExecutionError

MAX_LIMIT_OVERRUN_RAD = float(np.deg2rad(1.0))
"""Largest joint-limit overrun of a plan's path that is saturated rather than refused."""
GROUND_EPS_M = 1e-9
"""Ground heights within this of 0 are the flat ground z = 0 (float rounding of a plan)."""
MAX_JOINT_SPEED_RAD_S = 10.0
"""A commanded joint faster than this (0.2 rad between two 50 Hz samples) is an IK branch
switch, not a motion: a switch jumps by tens of degrees, while with the default move timing
even a swing that carries a foot past its hip-yaw axis turns the hip yaw at about 4 rad/s."""


@dataclass(frozen=True)
class TimedMove:
    """A move of the plan with its start and end time (s since the run start)."""

    move: Move
    t_start: float
    t_end: float


@dataclass(frozen=True)
class Schedule:
    """The timed plan: moves in order, the run duration (s) and the pose before move 0."""

    moves: tuple[TimedMove, ...]
    duration_s: float
    initial: Waypoint

    def still_windows(self) -> list[tuple[float, float]]:
        """(start, end) s of every interval in which the robot holds still."""
        edges = [0.0]
        for tm in self.moves:
            edges += [tm.t_start, tm.t_end]
        edges.append(self.duration_s)
        return [(a, b) for a, b in zip(edges[::2], edges[1::2], strict=True) if b > a]

    def is_still(self, t_s: np.ndarray) -> np.ndarray:
        """(N,) bool: sample times inside a still window (ends included)."""
        t = np.asarray(t_s, dtype=float)
        out = np.zeros(t.shape, dtype=bool)
        for a, b in self.still_windows():
            out |= (t >= a) & (t <= b)
        return out


def schedule_plan(plan: GaitPlan, cfg: SimulationConfig, hold_s: float | None = None) -> Schedule:
    """Times of every move: kind durations from ``cfg``, ``hold_s`` (default cfg.hold_s)
    still after each move, the initial and final holds around the run."""
    if not plan.moves:
        raise PlanExecutionError(f"the {plan.kind} plan has no moves; nothing to simulate")
    hold = cfg.hold_s if hold_s is None else hold_s
    t = cfg.initial_hold_s
    timed = []
    for k, move in enumerate(plan.moves):
        dur = cfg.move_duration_s(move.kind)
        timed.append(TimedMove(move=move, t_start=t, t_end=t + dur))
        t += dur + (hold if k < len(plan.moves) - 1 else 0.0)
    return Schedule(moves=tuple(timed), duration_s=t + cfg.final_hold_s,
                    initial=plan.moves[0].start)


@dataclass(frozen=True)
class Commanded:
    """Commanded state of N samples. base_pose (N, 7); contacts_world_m (N, L, 3) IK targets;
    q_rad (N, J) within the joint limits; move_index (N,) index into Schedule.moves (-1 while
    still); limit_overrun_rad (N,) how far the IK solution passed a limit before saturation;
    ground_world_m (N, L) height of the ground under every foot in {W}, m (module docstring)."""

    base_pose: np.ndarray
    contacts_world_m: np.ndarray
    q_rad: np.ndarray
    move_index: np.ndarray
    limit_overrun_rad: np.ndarray
    ground_world_m: np.ndarray


def min_jerk(u: np.ndarray) -> np.ndarray:
    """s(u) = 10u^3 - 15u^4 + 6u^5 on u clipped to [0, 1]."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def slerp(q0: np.ndarray, q1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Row-wise slerp of unit quaternions (N, 4) x y z w at fractions s (N,); shortest arc."""
    q0 = q0 / np.linalg.norm(q0, axis=1, keepdims=True)
    q1 = q1 / np.linalg.norm(q1, axis=1, keepdims=True)
    dot = np.sum(q0 * q1, axis=1)
    q1 = np.where(dot[:, None] < 0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    small = theta < 1e-8
    sin_t = np.where(small, 1.0, np.sin(theta))
    w0 = np.where(small, 1.0 - s, np.sin((1.0 - s) * theta) / sin_t)
    w1 = np.where(small, s, np.sin(s * theta) / sin_t)
    out = w0[:, None] * q0 + w1[:, None] * q1
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def _stack(waypoints: list[Waypoint]) -> dict[str, np.ndarray]:
    contacts = np.stack([w.contacts_world_m for w in waypoints])
    ground = contacts[..., 2] - np.stack([w.lift_m for w in waypoints])
    return {
        "pose": np.stack([w.base_pose for w in waypoints]),
        "q": np.stack([w.q_rad for w in waypoints]),
        "contacts": contacts,
        # rounding of flat plans (1e-16) is flat ground, exactly (bit-identical logs)
        "ground": np.where(np.abs(ground) <= GROUND_EPS_M, 0.0, ground),
    }


def _interpolate(schedule: Schedule, t: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Base pose (N, 7), contact targets (N, L, 3), linear IK reference (N, J), move index
    (N,) (-1 while still) and ground height under every foot (N, L) m at times ``t`` (N,) s
    (module docstring)."""
    starts = np.array([tm.t_start for tm in schedule.moves])
    ends = np.array([tm.t_end for tm in schedule.moves])
    # index of the last move started at or before t (-1 before the first move)
    k = np.searchsorted(starts, t, side="right") - 1
    moving = (k >= 0) & (t < ends[np.maximum(k, 0)])
    # waypoint table: 0 = initial, 2m+1 = start of move m, 2m+2 = goal of move m
    table = [schedule.initial]
    for tm in schedule.moves:
        table += [tm.move.start, tm.move.goal]
    wp = _stack(table)
    a = np.where(k < 0, 0, np.where(moving, 2 * k + 1, 2 * k + 2))
    b = np.where(moving, 2 * k + 2, a)
    dur = np.where(moving, ends[np.maximum(k, 0)] - starts[np.maximum(k, 0)], 1.0)
    s = np.where(moving, min_jerk((t - starts[np.maximum(k, 0)]) / dur), 0.0)
    pose = np.empty((t.size, 7))
    pose[:, :3] = wp["pose"][a, :3] + s[:, None] * (wp["pose"][b, :3] - wp["pose"][a, :3])
    pose[:, 3:] = slerp(wp["pose"][a, 3:], wp["pose"][b, 3:], s)
    contacts = wp["contacts"][a] + s[:, None, None] * (wp["contacts"][b] - wp["contacts"][a])
    q_ref = wp["q"][a] + s[:, None] * (wp["q"][b] - wp["q"][a])
    ground = wp["ground"][a] + s[:, None] * (wp["ground"][b] - wp["ground"][a])
    return pose, contacts, q_ref, np.where(moving, k, -1), ground


def commanded_state(robot: Robot, schedule: Schedule, t_s: np.ndarray,
                    slip_xy_m: np.ndarray | None = None) -> Commanded:
    """Commanded pose, contact targets and IK joint angles at times ``t_s`` (N,) s;
    ``slip_xy_m`` (N, L, 2) m: horizontal offsets of the contact targets (a foot sliding,
    :mod:`pipeline.simulate.slip`); a sliding foot follows the ground's plane
    (:func:`ground_gradient`): on a slope a downhill slide also lowers it, and the ground
    under it, by the slope's rise over the slide (zero on level ground)."""
    t = np.asarray(t_s, dtype=float)
    pose, contacts, q_ref, move_index, ground = _interpolate(schedule, t)
    if slip_xy_m is not None:
        grad = ground_gradient(contacts[..., :2], ground)
        dz = np.einsum("nk,nlk->nl", grad, slip_xy_m)
        contacts[..., :2] += slip_xy_m
        contacts[..., 2] += dz
        ground = ground + dz
    q, overrun = _saturating_ik(robot, pose, contacts, q_ref)
    return Commanded(base_pose=pose, contacts_world_m=contacts, q_rad=q,
                     move_index=move_index, limit_overrun_rad=overrun, ground_world_m=ground)


def ground_gradient(xy_m: np.ndarray, ground_m: np.ndarray) -> np.ndarray:
    """(N, 2) the gradient (dz/dx, dz/dy) of the plane fitted by least squares through the
    ground under every foot, (N, L, 2) m horizontal positions and (N, L) m heights in {W}
    (exact on an inclined plane; on uneven footfalls their best plane); zero where the
    heights are all equal (level ground) or the feet span no plane."""
    xy = np.asarray(xy_m, float)
    z = np.asarray(ground_m, float)
    c = xy - xy.mean(axis=1, keepdims=True)
    dz = z - z.mean(axis=1, keepdims=True)
    a = np.einsum("nli,nlj->nij", c, c)
    rhs = np.einsum("nli,nl->ni", c, dz)
    ok = (np.abs(dz).max(axis=1) > 0) & (np.linalg.det(a) > 1e-12)
    out = np.zeros((len(z), 2))
    if ok.any():
        out[ok] = np.linalg.solve(a[ok], rhs[ok][..., None])[..., 0]
    return out


def _saturating_ik(robot: Robot, pose: np.ndarray, contacts: np.ndarray, q_ref: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """IK within the limits; failing that, IK with limits widened by MAX_LIMIT_OVERRUN_RAD,
    then saturated at the true limits. Returns q (N, J) and the overrun (N,) rad."""
    try:
        return solve_ik(robot, pose, contacts, q_ref), np.zeros(len(pose))
    except UnreachableError as strict_err:
        relaxed = dataclasses.replace(robot, q_min_rad=robot.q_min_rad - MAX_LIMIT_OVERRUN_RAD,
                                      q_max_rad=robot.q_max_rad + MAX_LIMIT_OVERRUN_RAD)
        try:
            q = solve_ik(relaxed, pose, contacts, q_ref)
        except UnreachableError as err:
            raise PlanExecutionError(f"executing the plan: {err} (also with the joint limits "
                                     f"widened by {np.rad2deg(MAX_LIMIT_OVERRUN_RAD):g} deg)"
                                     ) from strict_err
    over = np.maximum(robot.q_min_rad - q, q - robot.q_max_rad).clip(min=0.0)
    return np.clip(q, robot.q_min_rad, robot.q_max_rad), over.max(axis=1)


def branch_switches(robot: Robot, schedule: Schedule, t_s: np.ndarray, q_rad: np.ndarray
                    ) -> list[dict[str, object]]:
    """Where the joint angles (N, J) at sorted times ``t_s`` (N,) s move faster than
    MAX_JOINT_SPEED_RAD_S: IK branch switches (the plan's interpolated path is not continuous
    within the joint limits, e.g. its waypoints put a leg on different IK branches).

    One dict per (move, joint): move index, label and step (None while still), joint name,
    t_first_s / t_last_s (s since the start) of its too-fast sample pairs, samples (their
    count) and max_jump_deg (the largest jump between two samples, deg)."""
    if len(t_s) < 2:
        return []
    speed = np.abs(np.diff(q_rad, axis=0)) / np.diff(t_s)[:, None]
    groups: dict[tuple[int, int], dict[str, object]] = {}
    for i, j in zip(*np.nonzero(speed > MAX_JOINT_SPEED_RAD_S), strict=True):
        t = float(0.5 * (t_s[i] + t_s[i + 1]))
        k = next((n for n, tm in enumerate(schedule.moves) if tm.t_start <= t <= tm.t_end), -1)
        jump = float(np.rad2deg(abs(q_rad[i + 1, j] - q_rad[i, j])))
        ev = groups.get((k, int(j)))
        if ev is None:
            move = schedule.moves[k].move if k >= 0 else None
            groups[(k, int(j))] = {
                "move": None if move is None else move.index,
                "label": None if move is None else move.label,
                "step": None if move is None else move.step,
                "joint": robot.joint_names[j], "t_first_s": t, "t_last_s": t, "samples": 1,
                "max_jump_deg": jump,
            }
        else:
            ev["t_last_s"] = t
            ev["samples"] = int(ev["samples"]) + 1  # type: ignore[call-overload]
            ev["max_jump_deg"] = max(float(ev["max_jump_deg"]), jump)  # type: ignore[arg-type]
    return sorted(groups.values(), key=lambda e: (float(e["t_first_s"]), str(e["joint"])))  # type: ignore[arg-type]


def describe_switch(event: dict[str, object]) -> str:
    """One line about a branch switch of :func:`branch_switches`."""
    where = ("while holding still" if event["move"] is None else
             f"in move {event['move']} ({event['label']}, step {event['step']})")
    return (f"joint {event['joint']} jumps by up to {event['max_jump_deg']:.1f} deg between "
            f"two samples {where}, t = {event['t_first_s']:.2f} s")
