"""The body schedule of a logged walk, step by step: the thesis' rule where it reaches, else the
pose the log shows (thesis §3.5, §4.5.3; issue: prediction over any logged walk).

In: a robot (with payload), a :class:`~pipeline.gait.walkfootfalls.WalkFootfalls`, the rule's
body poses (n+1, 7) of :func:`pipeline.gait.walkref.rule_body_poses`, the lift height (m) and
the springs (to un-sag a logged pose that has no commanded twin). Out: one
:class:`StepSchedule` per step (:func:`choose_schedules`) and the reference plans over the
steps that can be predicted (:func:`segment_plans`): one :class:`WalkSegment` per run of
consecutive predictable steps.

Per step k (legs lift one at a time, footfalls fixed): the candidates are the rule's pose
b_k, then the logged commanded poses (:class:`~pipeline.gait.walkfootfalls.StepFootfall`: at
the lift and at the plant, the body moving between them during the swing where the log shows
it; without a commanded pose, without springs the logged pose itself, with springs the
commanded pose that sags onto it), with the stepping tire at the clearance the log shows
(``StepFootfall.lift_height_m``; the rule's candidate keeps the planner's).
A candidate is taken if every move of the step is executable at it: the body shift into it
from the previous step's pose, then lift, swing and plant, each sampled at
:data:`~pipeline.gait.reference.CHECK_FRACTIONS` along the simulator's interpolation, by leg IK
within the joint limits and with the support polygon around the centre of mass (SSM > 0,
§3.3.1). Schedule ``"rule"`` when the rule's pose passes, ``"logged"`` when only the log's
does, ``"unreachable"`` when none does, each with the reason (the first failure of each
candidate). An unreachable step is left out alone: the walk's footfalls still advance, and
the next step starts a new segment from its own pose with every foot down.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from pipeline.errors import SwaylabError, UnreachableError
from pipeline.gait.reference import CHECK_FRACTIONS, MIN_SSM_M, plan_from_footfalls
from pipeline.gait.skeleton import GaitPlan, Move, Waypoint
from pipeline.gait.stability import convex_hull_ccw, static_stability_margin
from pipeline.gait.walkfootfalls import StepFootfall, WalkFootfalls
from pipeline.robot.ik import solve_ik, solve_ik_reachable
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.statics.springs import Springs

SCHEDULES = ("rule", "logged", "unreachable")
SAME_POSE_M = 1e-9


@dataclass(frozen=True)
class StepSchedule:
    """How step ``step`` (1-based, leg ``leg``) is predicted: ``schedule`` one of
    :data:`SCHEDULES`; ``reason`` why (empty for the rule); ``base_pose_commanded`` (7,) the
    body pose used at the lift and ``base_pose_commanded_at_plant`` (7,) at the plant (the
    body moves between them during the swing; both None if unreachable)."""

    step: int
    leg: int
    schedule: str
    reason: str
    base_pose_commanded: np.ndarray | None
    base_pose_commanded_at_plant: np.ndarray | None = None
    lift_height_m: float | None = None
    """The stepping tire's clearance (m) during the swing (None: the planner's)."""

    @property
    def plant_pose(self) -> np.ndarray | None:
        """The pose at the plant (the lift's if not given)."""
        return (self.base_pose_commanded if self.base_pose_commanded_at_plant is None
                else self.base_pose_commanded_at_plant)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready row: step, leg, schedule, reason."""
        return {"step": self.step, "leg": self.leg, "schedule": self.schedule,
                "reason": self.reason}


@dataclass(frozen=True)
class WalkSegment:
    """Consecutive predictable steps: ``first_step`` the walk's number of its step 1;
    ``plan`` the reference plan over them (its steps numbered from 1)."""

    first_step: int
    plan: GaitPlan


def _interp(a: np.ndarray, b: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Body poses (K, 7) from ``a`` to ``b`` (7,) at fractions ``f`` (K,): position linear,
    attitude slerp (the simulator's rule, :func:`~pipeline.gait.skeleton.sample_move`)."""
    slerp = Slerp([0.0, 1.0], Rotation.from_quat(np.stack([a[3:], b[3:]])))
    pos = a[:3] + f[:, None] * (b[:3] - a[:3])
    return np.concatenate([pos, slerp(f).as_quat()], axis=1)


def step_samples(prev_pose: np.ndarray | None, pose: np.ndarray, feet: np.ndarray, leg: int,
                 target: np.ndarray, lift_height_m: float,
                 plant_pose: np.ndarray | None = None
                 ) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
    """Per move of the step (shift into ``pose`` if ``prev_pose`` is given and differs, lift,
    swing -- the body moving to ``plant_pose`` if given --, plant): (kind, body poses (K, 7),
    contacts (K, L, 3), loaded (K, L)) at ``CHECK_FRACTIONS``. ``feet`` (L, 3) the footfalls
    before the step."""
    at_plant = pose if plant_pose is None else plant_pose
    f = CHECK_FRACTIONS
    li = leg - 1
    up = np.array([0.0, 0.0, lift_height_m])
    c_l, c_d, c_g = feet.copy(), feet.copy(), feet.copy()
    c_l[li] += up
    c_d[li] = target + up
    c_g[li] = target
    all_down = np.ones(len(feet), bool)
    lifted = all_down.copy()
    lifted[li] = False
    out = []
    if prev_pose is not None and not np.allclose(prev_pose, pose, atol=SAME_POSE_M):
        out.append(("shift", _interp(prev_pose, pose, f), np.repeat(feet[None], len(f), 0),
                    np.tile(all_down, (len(f), 1))))
    for kind, a, b, p0, p1 in (("lift", feet, c_l, pose, pose),
                               ("swing", c_l, c_d, pose, at_plant),
                               ("plant", c_d, c_g, at_plant, at_plant)):
        cont = a[None] + f[:, None, None] * (b - a)[None]
        loaded = np.tile(lifted, (len(f), 1))
        if kind == "plant":
            loaded[-1] = True  # planted at the end
        out.append((kind, _interp(p0, p1, f), cont, loaded))
    return out


def min_ssm(contacts: np.ndarray, loaded: np.ndarray, com: np.ndarray) -> float:
    """The least SSM (m, §3.3.1) over K samples: contacts (K, L, 3) {W}, loaded (K, L), CoM
    (K, 3); the value of :func:`~pipeline.gait.stability.static_stability_margin` per sample,
    its support polygon made once for the samples that share their loaded feet's points (the
    feet that stay down during a move); -inf where fewer than three span a polygon."""
    groups: dict[bytes, list[int]] = {}
    for k in range(len(com)):
        pts = contacts[k][loaded[k]]
        groups.setdefault(loaded[k].tobytes() + pts.tobytes(), []).append(k)
    out = float("inf")
    for idx in groups.values():
        pts = contacts[idx[0]][loaded[idx[0]], :2]
        hull = convex_hull_ccw(pts) if len(pts) >= 3 else np.zeros(0, int)
        if len(hull) < 3:
            return float("-inf")
        a = pts[hull]
        e = np.roll(a, -1, axis=0) - a
        inward = np.stack([-e[:, 1], e[:, 0]], axis=1) / np.linalg.norm(e, axis=1)[:, None]
        d = np.einsum("khi,hi->kh", com[idx, None, :2] - a[None], inward)
        out = min(out, float(d.min()))
    return out


def step_unreachable(robot: Robot, prev_pose: np.ndarray | None, pose: np.ndarray,
                     feet: np.ndarray, leg: int, target: np.ndarray, lift_height_m: float,
                     q_hint: np.ndarray, plant_pose: np.ndarray | None = None,
                     batched: bool = True) -> str:
    """Why the step cannot be walked at body pose ``pose`` (7,) (and ``plant_pose`` at the
    plant, if given) (module docstring), or "" if it can. ``batched``: the IK and CoM of
    every move's samples in one batch (the IK again only to word the first failure); False:
    the plain path, move by move."""
    if not np.isfinite(pose).all() or (plant_pose is not None
                                       and not np.isfinite(plant_pose).all()):
        return "without a body pose"
    if not np.isfinite(target).all():
        return "without a footfall: the log never shows the foot planted"
    if not np.isfinite(feet).all():
        return "without a supporting foot's footfall (an earlier step was never planted)"
    samples = step_samples(prev_pose, pose, feet, leg, target, lift_height_m, plant_pose)
    n_f, n_ok, com_all = len(CHECK_FRACTIONS), -1, np.empty((0, 3))
    if batched:
        q_all, ok_all = solve_ik_reachable(robot, np.concatenate([s[1] for s in samples]),
                                           np.concatenate([s[2] for s in samples]), q_hint)
        n_ok = len(samples) if ok_all.all() else int(np.flatnonzero(~ok_all)[0]) // n_f
        if n_ok:
            com_all = leg_kinematics(robot, np.concatenate([s[1] for s in samples[:n_ok]]),
                                     q_all[:n_ok * n_f], jacobians=False, gravity=False
                                     ).com_world_m
    for k, (kind, base, cont, loaded) in enumerate(samples):  # the first failure, in order
        if not batched or k == n_ok:
            try:
                q = solve_ik(robot, base, cont, q_hint)
            except UnreachableError as err:
                why = re.sub(r" \(sample \d+\)", "", str(err)).removesuffix(
                    "; move the footfall or the body")
                return f"unreachable at the {kind}: {why}"
            com_all = leg_kinematics(robot, base, q, jacobians=False, gravity=False
                                     ).com_world_m
        com = com_all[k * n_f:(k + 1) * n_f] if batched and k < n_ok else com_all
        ssm = (min_ssm(cont, loaded, com) if batched else
               min(static_stability_margin(c, ld, g) for c, ld, g in zip(cont, loaded, com,
                                                                          strict=True)))
        if not ssm > MIN_SSM_M:
            return f"not statically stable at the {kind} (SSM {ssm:.3f} m)"
    return ""


def logged_commanded_pose(robot: Robot, st: StepFootfall, feet: np.ndarray,
                          lift_height_m: float, q_hint: np.ndarray,
                          springs: Springs | None) -> np.ndarray | None:
    """The commanded body pose (7,) of a step from the log: ``base_pose_commanded`` if given;
    else from ``base_pose_logged``: itself without springs, with springs the commanded pose
    whose pose after sag it is (:func:`pipeline.gait.footfalls.unsagged_pose`, with the
    stepping foot ``lift_height_m`` above its old footfall). None without either."""
    if st.base_pose_commanded is not None:
        return np.asarray(st.base_pose_commanded, float)
    if st.base_pose_logged is None:
        return None
    logged = np.asarray(st.base_pose_logged, float)
    if springs is None or not np.isfinite(feet).all():
        return logged
    from pipeline.statics.unsag import unsagged_pose

    li = st.leg - 1
    lifted = feet.copy()
    lifted[li, 2] += lift_height_m
    lift_m = np.zeros(len(feet))
    lift_m[li] = np.inf
    try:
        pose, _q, _err = unsagged_pose(robot, logged, lifted, lift_m, q_hint, springs)
    except SwaylabError:
        return logged
    return pose


def choose_schedules(robot: Robot, walk: WalkFootfalls, rule_poses: np.ndarray,
                     lift_height_m: float, q_hint: np.ndarray,
                     springs: Springs | None = None, batched: bool = True
                     ) -> tuple[StepSchedule, ...]:
    """One :class:`StepSchedule` per step of ``walk`` (module docstring). ``rule_poses``
    (n+1, 7): the rule's body pose during each step and after the last shift; ``batched``
    as :func:`step_unreachable`."""
    feet = np.asarray(walk.initial_contacts_world_m, float).copy()
    start = np.asarray(walk.initial_base_pose, float)
    start = np.concatenate([start[:3], start[3:] / np.linalg.norm(start[3:])])
    prev: np.ndarray | None = start
    try:
        solve_ik(robot, start, feet[None], q_hint)
    except UnreachableError:
        prev = None
    out = []
    for k, st in enumerate(walk.steps, start=1):
        target = np.asarray(st.contact_world_m, float)
        rule = np.asarray(rule_poses[k - 1], float)
        why_rule = step_unreachable(robot, prev, rule, feet, st.leg, target, lift_height_m,
                                    q_hint, batched=batched)
        choice: StepSchedule
        if not why_rule:
            choice = StepSchedule(k, st.leg, "rule", "", rule)
        else:
            logged = logged_commanded_pose(robot, st, feet, lift_height_m, q_hint, springs)
            at_plant = (None if st.base_pose_commanded_at_plant is None or logged is None
                        else np.asarray(st.base_pose_commanded_at_plant, float))
            h = lift_height_m if st.lift_height_m is None else float(st.lift_height_m)
            why_log = ("not in the log" if logged is None else
                       step_unreachable(robot, prev, logged, feet, st.leg, target, h, q_hint,
                                        at_plant, batched))
            if logged is not None and not why_log:
                choice = StepSchedule(k, st.leg, "logged", f"rule {why_rule}", logged,
                                      at_plant, st.lift_height_m)
            else:
                choice = StepSchedule(k, st.leg, "unreachable",
                                      f"rule {why_rule}; logged pose {why_log}", None)
        out.append(choice)
        prev = choice.plant_pose
        feet = feet.copy()
        feet[st.leg - 1] = target
    return tuple(out)


def segment_plans(robot: Robot, walk: WalkFootfalls, schedules: tuple[StepSchedule, ...],
                  rule_poses: np.ndarray, lift_height_m: float, q_hint: np.ndarray, *,
                  step_length_m: float, heading_rad: float) -> list[WalkSegment]:
    """The reference plans over each run of predictable steps (module docstring): the body at
    each step's chosen pose, the walk's first segment shifting there from the start pose
    (when it differs), the last step followed by the rule's final shift when it used the
    rule and that shift is executable."""
    feet = np.asarray(walk.initial_contacts_world_m, float).copy()
    before: list[np.ndarray] = []
    for st in walk.steps:
        before.append(feet.copy())
        feet = feet.copy()
        feet[st.leg - 1] = np.asarray(st.contact_world_m, float)
    runs: list[list[StepSchedule]] = []
    for s in schedules:
        if s.schedule == "unreachable":
            runs.append([])
        elif not runs:
            runs.append([s])
        else:
            runs[-1].append(s)
    segments = []
    n = len(walk.steps)
    for run in (r for r in runs if r):
        k0 = run[0].step
        poses = [np.asarray(s.base_pose_commanded, float) for s in run]
        last = run[-1]
        final = np.asarray(last.plant_pose, float)
        if last.step == n and last.schedule == "rule":
            final_rule = np.asarray(rule_poses[n], float)
            end_feet = feet
            try:
                solve_ik(robot, _interp(final, final_rule, CHECK_FRACTIONS),
                         np.repeat(end_feet[None], len(CHECK_FRACTIONS), 0), q_hint)
                final = final_rule
            except UnreachableError:
                pass
        c0 = before[k0 - 1]
        q0 = solve_ik(robot, poses[0], c0[None], q_hint)[0]
        steps = [walk.steps[s.step - 1] for s in run]
        legs = [int(st.leg) for st in steps]
        plan = plan_from_footfalls(
            robot, np.array([*poses, final]), q0, c0, legs,
            np.array([np.asarray(st.contact_world_m, float) for st in steps]),
            np.array([lift_height_m if s.lift_height_m is None else s.lift_height_m
                      for s in run]),
            plant_bases=np.array([np.asarray(s.plant_pose, float) for s in run]),
            sequence=tuple(dict.fromkeys(int(s.leg) for s in walk.steps)),
            step_length_m=step_length_m,
            distance_m=float(np.linalg.norm(final[:2] - walk.initial_base_pose[:2])),
            heading_rad=heading_rad)
        start = np.asarray(walk.initial_base_pose, float)
        start = np.concatenate([start[:3], start[3:] / np.linalg.norm(start[3:])])
        if k0 == 1 and not np.allclose(start, poses[0], atol=SAME_POSE_M):
            try:
                plan = with_leading_shift(robot, plan, start, q0)
            except UnreachableError:  # the start pose cannot reach its footfalls: none
                pass
        segments.append(WalkSegment(first_step=k0, plan=plan))
    return segments


def with_leading_shift(robot: Robot, plan: GaitPlan, start_pose: np.ndarray,
                       q_hint: np.ndarray) -> GaitPlan:
    """``plan`` preceded by a body shift of its step 1 from ``start_pose`` (7,) to its first
    pose, every foot on its start footfall."""
    first = plan.moves[0].start
    q = solve_ik(robot, start_pose, first.contacts_world_m[None], q_hint)[0]
    w0 = Waypoint(base_pose=np.array(start_pose, float), q_rad=q,
                  contacts_world_m=first.contacts_world_m, lift_m=first.lift_m)
    shift = Move(index=0, step=1, kind="shift", leg=None, start=w0, goal=first)
    moves = (shift, *(dataclasses.replace(m, index=m.index + 1) for m in plan.moves))
    return dataclasses.replace(plan, moves=moves)

