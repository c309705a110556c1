"""The reference gait over given footfalls (thesis §3.5, §4.5.3).

In: a robot and a :class:`~pipeline.gait.walkfootfalls.WalkFootfalls` (any walk: planned by
swaylab or not, any number of steps, any leg order, any standing height). Out: the rule's
body pose at every step and the fitted :class:`BodySchedule` (:func:`rule_body_poses`, which
:func:`pipeline.gait.footfalls.predict_walk` uses on every step the rule can walk,
:mod:`pipeline.gait.walkschedule`), or the reference
:class:`~pipeline.gait.skeleton.GaitPlan` with the rule on every step
(:func:`reference_plan_for_walk`).

Reference body rule over given footfalls. The reference planner
(:func:`~pipeline.gait.reference.plan_reference_gait`) keeps the start height and attitude and
moves the body along the heading d only in the shift after each step, by the schedule
b_j = sigma R_j (R_j = sum_{i<j} min(1, (i+1)/L), the first-cycle ramp, sigma = lambda / L)
up to the walk's end, where the last shift is shortened to the total distance D (b_N = D).
It places the foot of step k at its start footfall (plus a lateral stance outset) advanced
by the mean body displacement over its coming support phase:
    s_k = (t_k - c0_leg) . d = mean_{j=k..k+L} b_min(j, N).
Given footfalls, this module inverts that rule. The direction d is given
(``heading_world_rad``) or chosen among the faces of the start body frame within
``FACE_SNAP_DEG`` of the mean foot displacement and that displacement's own direction, as the
one whose fit (below) explains the footfalls best (the planner walks out of faces; the lateral
stance outsets of a partial first cycle tilt the mean displacement by up to ~25 deg). For every
possible end N (n .. n+L, where N >= n+L means the walk goes on past the log), the s_k are
linear in (sigma, D), fitted by least squares; the N with the smallest residual wins (on a tie,
the walk that goes on: short walks leave the fit underdetermined). For a
walk swaylab planned the residual is zero and the body poses are the planner's to rounding; for
any other walk they are the reference schedule that best explains the footfalls. The body
keeps the start pose's height and attitude (the logged standing height).

Robots whose gait shifts the body into the next support polygon before each lift (the
``"before_lift"`` schedule of :mod:`pipeline.gait.gaitdefaults`: every robot but ATHLETE, e.g.
a quadruped's crawl) then get the planner's own placement over these footfalls: each step's body
moved from b_k to the nearest position keeping the robot's minimum SSM over the other feet
(:func:`pipeline.gait.crawl.stable_body_poses`), so a walk the crawl planner made gets its body
poses back; where that placement fails (a foot out of reach, no such position) the nominal b_k
are kept and :mod:`pipeline.gait.walkschedule` judges them step by step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.errors import UnreachableError
from pipeline.gait.crawl import shift_first, stable_body_poses
from pipeline.gait.errors import FootfallsError, GaitPlanningError
from pipeline.gait.formula import face_heading_rad
from pipeline.gait.gaitdefaults import gait_defaults
from pipeline.gait.reference import MIN_SSM_M, check_plan, plan_from_footfalls
from pipeline.gait.skeleton import GaitPlan, Waypoint
from pipeline.gait.walkfootfalls import WalkFootfalls
from pipeline.robot.ik import solve_ik
from pipeline.robot.model import Robot
from pipeline.robot.poses import driving_pose

FACE_SNAP_DEG = 45.0


def _ramp(j: np.ndarray, n_legs: int) -> np.ndarray:
    """R_j = sum_{i<j} min(1, (i+1)/L) (module docstring), for integer j >= 0."""
    full = np.concatenate([[0.0], np.cumsum(np.minimum(1.0, (np.arange(int(j.max()) + 1) + 1)
                                                       / n_legs))])
    return full[j]


@dataclass(frozen=True)
class BodySchedule:
    """The reference body schedule fitted to a walk: direction (3,) unit in {W}; sigma_m the
    steady shift; end_step N (a value >= n + L: the walk goes on); distance_m D (NaN if the walk
    goes on); displacement_m (n+1,) b_0..b_n along the direction; residual_m the RMS misfit
    of the footfalls along the direction (0 for a swaylab plan)."""

    direction: np.ndarray
    sigma_m: float
    end_step: int
    distance_m: float
    displacement_m: np.ndarray
    residual_m: float


def candidate_directions(walk: WalkFootfalls, n_legs: int) -> list[np.ndarray]:
    """Unit horizontal walking directions (3,) in {W} to try (module docstring): the given
    heading alone, else the faces of the start body frame within ``FACE_SNAP_DEG`` of the
    mean foot displacement, then that displacement's own direction."""
    if walk.heading_world_rad is not None:
        h = float(walk.heading_world_rad)
        return [np.array([np.cos(h), np.sin(h), 0.0])]
    yaw = float(Rotation.from_quat(walk.initial_base_pose[3:]).as_euler("ZYX")[0])
    foot = np.array(walk.initial_contacts_world_m, dtype=float)
    total = np.zeros(3)
    for st in walk.steps:
        c = np.asarray(st.contact_world_m, float)
        if np.isfinite(c).all():  # a foot never planted moves nothing
            total += c - foot[st.leg - 1]
            foot[st.leg - 1] = c
    if np.hypot(total[0], total[1]) < 1e-6:
        return [np.array([np.cos(yaw), np.sin(yaw), 0.0])]
    heading = float(np.arctan2(total[1], total[0]))
    faces = yaw + np.array([face_heading_rad(k, n_legs) for k in range(1, n_legs + 1)])
    near = faces[np.abs(np.angle(np.exp(1j * (faces - heading)))) <= np.radians(FACE_SNAP_DEG)]
    return [np.array([np.cos(h), np.sin(h), 0.0]) for h in (*near, heading)]


def fit_body_schedule(walk: WalkFootfalls, n_legs: int, direction: np.ndarray) -> BodySchedule:
    """Least-squares inversion of the reference footfall rule (module docstring)."""
    n = len(walk.steps)
    c0 = np.asarray(walk.initial_contacts_world_m, float)
    s = np.array([(np.asarray(st.contact_world_m, float) - c0[st.leg - 1]) @ direction
                  for st in walk.steps])
    j = np.arange(n)[:, None] + np.arange(n_legs + 1)[None, :]  # (n, L+1) window indices
    r = _ramp(j, n_legs)
    ok = np.isfinite(s)  # steps never planted carry no footfall to fit
    best: tuple[float, int, float, float] | None = None
    for end in range(n + n_legs, n - 1, -1):  # ties: the simplest (the walk goes on)
        tail = j >= end
        a = np.where(tail, 0.0, r).mean(axis=1)
        b = tail.mean(axis=1)
        cols = np.stack([a, b], 1) if b[ok].any() else a[:, None]
        if not ok.any():
            best = best or (0.0, end, 0.0, float("nan"))
            continue
        coef, *_ = np.linalg.lstsq(cols[ok], s[ok], rcond=None)
        res = float(np.sqrt(np.mean((cols[ok] @ coef - s[ok]) ** 2)))
        if best is None or res < best[0] - 1e-9:
            best = (res, end, float(coef[0]), float(coef[1]) if len(coef) > 1 else float("nan"))
    assert best is not None
    res, end, sigma, dist = best
    jj = np.arange(n + 1)
    disp = np.where(jj < end, sigma * _ramp(jj, n_legs), dist)
    return BodySchedule(direction=direction, sigma_m=sigma, end_step=end, distance_m=dist,
                        displacement_m=disp, residual_m=res)


def rule_body_poses(robot: Robot, walk: WalkFootfalls, *, lift_height_m: float | None = None,
                    q_hint: np.ndarray | None = None) -> tuple[np.ndarray, BodySchedule]:
    """The reference rule's body poses (n+1, 7) over the footfalls of ``walk`` -- row k the
    pose during step k+1, the last row the pose after the final shift -- and the fitted
    schedule (module docstring). ``lift_height_m`` (default: the robot's) and ``q_hint`` (J,)
    (default: the stand's) serve the before-lift placement. Raises FootfallsError if the walk
    is malformed."""
    walk.check(robot.n_legs)
    n_legs = robot.n_legs
    fits = [fit_body_schedule(walk, n_legs, d) for d in candidate_directions(walk, n_legs)]
    sched = min(fits, key=lambda f: f.residual_m - 1e-9 * (f is fits[0]))
    base0 = np.array(walk.initial_base_pose, dtype=float)
    base0[3:] /= np.linalg.norm(base0[3:])
    bases = np.tile(base0, (len(walk.steps) + 1, 1))
    disp = np.nan_to_num(sched.displacement_m, nan=0.0)
    bases[:, :3] += disp[:, None] * sched.direction
    dflt = gait_defaults(robot)
    if dflt.body_schedule == "before_lift":
        bases = _placed_before_lift(robot, walk, bases, dflt.min_ssm_m,
                                    dflt.lift_height_m if lift_height_m is None
                                    else lift_height_m, q_hint)
    return bases, sched


def _placed_before_lift(robot: Robot, walk: WalkFootfalls, bases: np.ndarray, min_ssm_m: float,
                        lift_height_m: float, q_hint: np.ndarray | None) -> np.ndarray:
    """``bases`` (n+1, 7) with the steps' rows placed by the before-lift rule (module
    docstring), or unchanged where the rule cannot place them."""
    c0 = np.asarray(walk.initial_contacts_world_m, float)
    targets = np.array([np.asarray(st.contact_world_m, float) for st in walk.steps])
    start = np.asarray(walk.initial_base_pose, float)
    start = np.concatenate([start[:3], start[3:] / np.linalg.norm(start[3:])])
    if not (np.isfinite(c0).all() and np.isfinite(targets).all()):
        return bases
    hint = driving_pose(robot)[1] if q_hint is None else np.asarray(q_hint, float)
    try:
        q0 = solve_ik(robot, start, c0[None], hint)[0]
        poses = stable_body_poses(robot, bases, q0, c0, [int(st.leg) for st in walk.steps],
                                  targets, lift_height_m, min_ssm_m)
    except (UnreachableError, GaitPlanningError):
        return bases
    return np.vstack([poses, bases[len(walk.steps):]])


def reference_plan_for_walk(robot: Robot, walk: WalkFootfalls, *,
                            lift_height_m: float | None = None,
                            q_hint: np.ndarray | None = None) -> tuple[GaitPlan, BodySchedule]:
    """The reference gait over the footfalls of ``walk`` with the rule's body pose at every
    step (module docstring) and its fitted schedule. ``q_hint`` (J,) picks the IK branches
    (default: the driving pose's). Raises FootfallsError if the walk is malformed,
    unreachable or statically unstable (:mod:`pipeline.gait.walkschedule` predicts the
    steps the rule cannot reach at the poses the log shows instead)."""
    dflt = gait_defaults(robot)
    lift_height_m = dflt.lift_height_m if lift_height_m is None else lift_height_m
    hint = driving_pose(robot)[1] if q_hint is None else np.asarray(q_hint, float)
    bases, sched = rule_body_poses(robot, walk, lift_height_m=lift_height_m, q_hint=hint)
    n_legs = robot.n_legs
    direction = sched.direction
    base0 = np.asarray(walk.initial_base_pose, float)
    base0 = np.concatenate([base0[:3], base0[3:] / np.linalg.norm(base0[3:])])
    before_lift = dflt.body_schedule == "before_lift"
    c0 = np.asarray(walk.initial_contacts_world_m, float)
    try:
        q0 = solve_ik(robot, base0, c0[None], hint)[0]
    except UnreachableError as err:
        raise FootfallsError(f"the start pose cannot reach its footfalls: {err}") from err
    legs = [int(st.leg) for st in walk.steps]
    targets = np.array([np.asarray(st.contact_world_m, float) for st in walk.steps])
    heading = float(np.arctan2(direction[1], direction[0]))
    try:
        plan = plan_from_footfalls(robot, bases, q0, c0, legs, targets, lift_height_m,
                                   sequence=tuple(dict.fromkeys(legs)),
                                   step_length_m=n_legs * sched.sigma_m,
                                   distance_m=float(sched.displacement_m[-1]),
                                   heading_rad=heading)
        if before_lift:
            plan = shift_first(plan, Waypoint(base_pose=base0, q_rad=q0, contacts_world_m=c0,
                                              lift_m=np.zeros(n_legs)))
        checks = check_plan(robot, plan, q_ref=q0)
    except GaitPlanningError as err:
        raise FootfallsError(f"the reference gait over these footfalls: {err}") from err
    for chk in checks:
        if not chk.min_ssm_m > MIN_SSM_M:
            mv = plan.moves[chk.index]
            raise FootfallsError(f"the reference gait over these footfalls is not statically "
                                 f"stable at move {mv.index} ({mv.label}, step {mv.step}): SSM "
                                 f"{chk.min_ssm_m:.3f} m")
    return plan, sched
