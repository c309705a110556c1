"""The reference gait: a statically-stable, discontinuous crab gait (thesis §3.5, §4.5.3).

In: a :class:`~pipeline.robot.model.Robot`, a start pose (default: the standard driving pose),
a heading (face k or any angle in the start body frame {R}), a distance (m), a step length (m),
a lift height (m) and a sequence (default: the reverse wave of :mod:`pipeline.gait.formula`).
Out: a :class:`~pipeline.gait.skeleton.GaitPlan` of kind ``"reference"``: per step ``lift``,
``swing``, ``plant`` then a body ``shift``, each move from its start to its goal
:class:`~pipeline.gait.skeleton.Waypoint` (body pose, footfalls, lift heights, IK joint angles).

Body schedule. The body keeps its start height and attitude (a crab gait) and translates along
the heading only during shifts, one after every step. In steady state every shift has length
sigma = lambda / n (eq. 3.11; lambda = ``step_length_m`` is the stride: how far each foot moves
in a step and the body in a cycle). In the first cycle the shifts ramp up linearly,
sigma_k = sigma (k + 1) / n for k = 0..n-1: with equal shifts from the start the last leg of
the first cycle would lift from 5 sigma behind its nominal footfall, beyond ATHLETE's reach
(about 0.62 m at the driving height), which is why the thesis' first cycles differ (§4.5.3).
The last shift is shortened so the body advances exactly ``distance_m``.

Footfalls. A foot placed at step k lands at its nominal footfall plus the mean body displacement
over its coming support phase (the body positions b_k .. b_{k+n}, from its plant to its next lift,
capped at the final one): every foot is centred under the body while it supports it, so the gait
becomes periodic with steps of exactly lambda and feet between -lambda/2 and +lambda/2 of nominal.
The nominal footfall is the start contact point relative to the start body position; the feet
of the front and rear legs are moved ``stance_outset_m`` (default 0.20 m) away from the line of
motion through the body centre (legs in between by the cosine of their angle to the heading, so
the lateral legs keep their footfall). Why: on the driving pose's 1.60 m circle the corner feet
are 0.80 m off the centre line, only 0.19 m outside their hip-yaw axes, and the hip-yaw limits
(-100..220 deg) then leave legs 3 and 6 just 0.45 m of reach forward (leg 3) or back (leg 6),
less than lambda/2 = 0.48 m; a stance under the hips (0.61 m) is worse: a foot passing under
its hip-yaw axis flips the hip yaw by 180 deg (a singular, unreachable band). With the corner
feet 1.00 m off the centre line every corner leg reaches at least -0.55..+0.55 m along the
heading at ground and lift height. The first step of every leg moves its foot onto that
stance.

Default step length, 0.9524 m: the thesis walks 5 m out face 1 in 34 steps (5 cycles + 4 steps,
§4.5.3) with a shift after each step; with the first-cycle ramp the body advances
sigma (3.5 + 28) = 31.5 sigma = 5 m, so sigma = 0.1587 m and lambda = 6 sigma = 0.9524 m.

Waypoints of a step (Fig. 4.11): q_I initial, q_L lift (the stepping foot ``lift_height_m``
above its old footfall), q_D drop (the same height above the new footfall), q_G goal. Every
move is sampled at ``CHECK_FRACTIONS`` along the simulator's interpolation
(:func:`~pipeline.gait.skeleton.sample_move`) and checked for IK reachability, joint limits and
static stability (SSM > ``min_ssm_m`` of the loaded feet, eq. §3.3.1); a failure raises
:class:`~pipeline.gait.errors.GaitPlanningError` naming the move.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.errors import UnreachableError
from pipeline.gait.crawl import shift_first, stable_body_poses
from pipeline.gait.errors import GaitPlanningError
from pipeline.gait.formula import GaitKind, face_heading_rad, step_sequence
from pipeline.gait.gaitdefaults import (
    ATHLETE_DISTANCE_M,
    ATHLETE_LIFT_HEIGHT_M,
    ATHLETE_STANCE_OUTSET_M,
    ATHLETE_STEP_LENGTH_M,
    BodySchedule,
    gait_defaults,
)
from pipeline.gait.skeleton import GaitPlan, Move, MoveKind, Waypoint, sample_move
from pipeline.gait.stability import static_stability_margin
from pipeline.robot.ik import solve_ik
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.robot.poses import driving_pose

DEFAULT_DISTANCE_M = ATHLETE_DISTANCE_M
DEFAULT_N_STEPS_THESIS = 34
DEFAULT_STEP_LENGTH_M = ATHLETE_STEP_LENGTH_M
"""0.9524 m: 5 m in 34 steps with the first-cycle ramp (module docstring)."""
DEFAULT_LIFT_HEIGHT_M = ATHLETE_LIFT_HEIGHT_M
"""Tire clearance at the lift and drop waypoints (assumed; the thesis gives none)."""
DEFAULT_STANCE_OUTSET_M = ATHLETE_STANCE_OUTSET_M
SSM_TOL_M = 1e-6
"""The before-lift schedule puts the CoM at exactly ``min_ssm_m`` where it must: checked to
this tolerance (the fixed point of :mod:`pipeline.gait.crawl` is met to 1e-10 m)."""
CHECK_FRACTIONS = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
MIN_SSM_M = 0.0
MAX_STEPS = 10_000


@dataclass(frozen=True)
class MoveCheck:
    """Checks of one move over its samples: min SSM (m) of the loaded feet, max joint-limit
    violation (rad, 0 = within limits)."""

    index: int
    min_ssm_m: float
    limit_violation_rad: float


def shift_schedule(distance_m: float, step_length_m: float, n_legs: int,
                   n_steps: int | None = None) -> np.ndarray:
    """Body shift lengths (n_steps,) m after each step (see the module docstring)."""
    if not np.isfinite(distance_m) or distance_m <= 0:
        raise GaitPlanningError(f"distance must be > 0 m, got {distance_m!r}; a gait needs "
                                "somewhere to go")
    if not np.isfinite(step_length_m) or step_length_m <= 0:
        raise GaitPlanningError(f"step length must be > 0 m, got {step_length_m!r}")
    sigma = step_length_m / n_legs
    shifts: list[float] = []
    total = 0.0
    k = 0
    while total < distance_m - 1e-12:
        s = sigma * min(1.0, (k + 1) / n_legs)
        s = min(s, distance_m - total)
        shifts.append(s)
        total += s
        k += 1
        if k > MAX_STEPS:
            raise GaitPlanningError(
                f"{distance_m} m with step length {step_length_m} m needs over {MAX_STEPS} steps"
            )
    if n_steps is not None and n_steps != len(shifts):
        raise GaitPlanningError(
            f"{distance_m} m with step length {step_length_m:.4f} m takes {len(shifts)} steps, "
            f"not {n_steps}; give only one of n_steps and step_length_m"
        )
    return np.array(shifts)


def step_length_for(distance_m: float, n_steps: int, n_legs: int) -> float:
    """The stride lambda (m) for which ``shift_schedule`` covers ``distance_m`` in ``n_steps``."""
    if n_steps < 1:
        raise GaitPlanningError(f"n_steps must be >= 1, got {n_steps}")
    ramp = np.minimum(1.0, (np.arange(n_steps) + 1) / n_legs).sum()
    return float(distance_m / ramp * n_legs)


def _yaw_rotation(base_pose: np.ndarray) -> np.ndarray:
    return Rotation.from_quat(base_pose[3:]).as_matrix()


def plan_reference_gait(robot: Robot, *, distance_m: float | None = None, face: int = 1,
                        heading_rad: float | None = None, step_length_m: float | None = None,
                        lift_height_m: float | None = None,
                        sequence: tuple[int, ...] | None = None, n_steps: int | None = None,
                        kind: GaitKind | None = None,
                        start: tuple[np.ndarray, np.ndarray] | None = None,
                        stance_outset_m: float | None = None,
                        min_ssm_m: float | None = None,
                        body_schedule: BodySchedule | None = None) -> GaitPlan:
    """Plan the reference gait (module docstring); raises GaitPlanningError on bad input.

    ``heading_rad`` (in the start body frame, overrides ``face``); ``start`` = (base_pose (7,),
    q (J,)) with every foot on the ground (default :func:`~pipeline.robot.poses.driving_pose`:
    ATHLETE's driving pose, any other robot's ``[stand]``). Every other parameter left None
    takes the robot's default (:func:`~pipeline.gait.gaitdefaults.gait_defaults`: ATHLETE's
    thesis numbers, else scaled to the robot's size); ``step_length_m`` given only ``n_steps``
    is the stride that covers ``distance_m`` in ``n_steps``. ``body_schedule``
    ``"after_step"``: a shift after every step (this module); ``"before_lift"``: the body
    shifts into the next support polygon with SSM >= ``min_ssm_m`` before each lift
    (:mod:`pipeline.gait.crawl`).
    """
    n_legs = robot.n_legs
    base0, q0 = driving_pose(robot) if start is None else (np.asarray(start[0], float),
                                                           np.asarray(start[1], float))
    dflt = gait_defaults(robot)
    distance_m = dflt.distance_m if distance_m is None else float(distance_m)
    lift_height_m = dflt.lift_height_m if lift_height_m is None else float(lift_height_m)
    stance_outset_m = dflt.stance_outset_m if stance_outset_m is None else stance_outset_m
    min_ssm_m = dflt.min_ssm_m if min_ssm_m is None else float(min_ssm_m)
    schedule = dflt.body_schedule if body_schedule is None else body_schedule
    if schedule not in ("after_step", "before_lift"):
        raise GaitPlanningError(f"body_schedule must be 'after_step' or 'before_lift', got "
                                f"{schedule!r}")
    heading = face_heading_rad(face, n_legs) if heading_rad is None else float(heading_rad)
    if step_length_m is None:
        step_length_m = (dflt.step_length_m if n_steps is None
                         else step_length_for(distance_m, n_steps, n_legs))
    if not np.isfinite(lift_height_m) or lift_height_m <= 0:
        raise GaitPlanningError(f"lift height must be > 0 m, got {lift_height_m!r}")
    shifts = shift_schedule(distance_m, step_length_m, n_legs, n_steps)
    hips = robot.placement_pos_m[:, 0, :2]
    seq = step_sequence(hips, heading, kind or dflt.kind) if sequence is None else tuple(
        int(s) for s in sequence)
    if sorted(seq) != list(range(1, n_legs + 1)):
        raise GaitPlanningError(f"sequence {list(seq)} must name every leg 1..{n_legs} once")
    kin0 = leg_kinematics(robot, base0, q0[None], jacobians=False, gravity=False)
    contacts0 = kin0.contact_world_m[0]
    rot0 = _yaw_rotation(base0)
    direction = rot0 @ np.array([np.cos(heading), np.sin(heading), 0.0])
    direction[2] = 0.0
    direction /= np.linalg.norm(direction)

    if not -0.5 <= stance_outset_m <= 0.5:
        raise GaitPlanningError(f"stance_outset_m must lie in [-0.5, 0.5] m, got "
                                f"{stance_outset_m}")
    lateral = np.array([-direction[1], direction[0], 0.0])
    rel0 = contacts0 - base0[:3]
    side = np.sign(np.round(rel0 @ lateral, 9))
    along = np.abs(rel0 @ direction) / np.maximum(np.linalg.norm(rel0[:, :2], axis=1), 1e-9)
    weight = along / max(float(along.max()), 1e-9)  # 1 for the front/rear legs, 0 sideways
    nominal = contacts0 + stance_outset_m * (weight * side)[:, None] * lateral
    n = len(shifts)
    body_disp = np.concatenate([[0.0], np.cumsum(shifts)])  # (n+1,) along the heading
    bases = np.tile(base0, (n + 1, 1))
    bases[:, :3] += body_disp[:, None] * direction
    legs = [seq[k % n_legs] for k in range(n)]
    targets = np.array([nominal[leg - 1] + body_disp[np.minimum(np.arange(k, k + n_legs + 1),
                                                                   n)].mean() * direction
                        for k, leg in enumerate(legs)])
    tol = 0.0
    if schedule == "before_lift":
        poses = stable_body_poses(robot, bases, q0, contacts0, legs, targets, lift_height_m,
                                  min_ssm_m)
        bases = np.vstack([poses, bases[n:]])
        tol = SSM_TOL_M
    plan = plan_from_footfalls(robot, bases, q0, contacts0, legs, targets, lift_height_m,
                               sequence=seq, step_length_m=float(step_length_m),
                               distance_m=float(distance_m), heading_rad=heading)
    if schedule == "before_lift":
        plan = shift_first(plan, Waypoint(base_pose=base0, q_rad=q0, contacts_world_m=contacts0,
                                          lift_m=np.zeros(n_legs)))
    for chk in check_plan(robot, plan, q_ref=q0):
        if not chk.min_ssm_m > min_ssm_m - tol:
            mv = plan.moves[chk.index]
            raise GaitPlanningError(
                f"move {mv.index} ({mv.label}, step {mv.step}) is not statically stable: "
                f"SSM {chk.min_ssm_m:.3f} m <= {min_ssm_m} m; shorten the step length"
            )
    return plan


def plan_from_footfalls(robot: Robot, bases: np.ndarray, q0: np.ndarray, contacts0: np.ndarray,
                        legs: list[int], targets: np.ndarray,
                        lift_height_m: float | np.ndarray, *,
                        sequence: tuple[int, ...], step_length_m: float, distance_m: float,
                        heading_rad: float, kind: str = "reference",
                        plant_bases: np.ndarray | None = None) -> GaitPlan:
    """The skeleton of a one-leg-at-a-time walk with given body poses and footfalls.

    ``bases`` (n+1, 7): body pose during step k (row k) and after its shift (row k+1);
    ``plant_bases`` (n, 7), optional: the body pose of step k from its drop waypoint on (the
    body moves during the swing; default ``bases[:n]``);
    ``q0`` (J,) rad start joint angles (IK branch reference); ``contacts0`` (L, 3) m start
    footfalls; ``legs`` (n,) 1-based stepping legs; ``targets`` (n, 3) m their new footfalls
    in {W}; ``lift_height_m`` m, one for every step or (n,) one each. Per step: lift (foot
    ``lift_height_m`` above its old footfall), swing (the same
    height above the new one), plant, body shift. Joint angles by one batched IK call;
    an unreachable waypoint raises GaitPlanningError.
    """
    n_legs = robot.n_legs
    n = len(legs)
    foot = np.array(contacts0, dtype=float)
    wp_base, wp_contacts, wp_lift = [], [], []
    heights = np.broadcast_to(np.asarray(lift_height_m, float), (n,))
    at_plant = bases[:n] if plant_bases is None else plant_bases
    for k, leg in enumerate(legs):
        li = leg - 1
        up = np.array([0.0, 0.0, heights[k]])
        lifted = np.zeros(n_legs)
        lifted[li] = heights[k]
        c_i = foot.copy()
        c_l = foot.copy()
        c_l[li] = foot[li] + up
        c_d = foot.copy()
        c_d[li] = targets[k] + up
        foot = foot.copy()
        foot[li] = targets[k]
        c_g = foot.copy()
        zero = np.zeros(n_legs)
        wp_base += [bases[k], bases[k], at_plant[k], at_plant[k], bases[k + 1]]
        wp_contacts += [c_i, c_l, c_d, c_g, c_g]
        wp_lift += [zero, lifted, lifted, zero, zero]
    try:
        q_all = solve_ik(robot, np.array(wp_base), np.array(wp_contacts), q0)
    except UnreachableError as err:
        for k, leg in enumerate(legs):  # name the first step that fails
            rows = slice(5 * k, 5 * k + 5)
            try:
                solve_ik(robot, np.array(wp_base[rows]), np.array(wp_contacts[rows]), q0)
            except UnreachableError as step_err:
                raise GaitPlanningError(f"step {k + 1} (leg {leg}) is not reachable: {step_err};"
                                        " shorten the step length or distance") from err
        raise GaitPlanningError(f"{kind} gait: {err}") from err
    moves: list[Move] = []
    kinds: tuple[MoveKind, ...] = ("lift", "swing", "plant", "shift")
    for k in range(n):
        w = [Waypoint(base_pose=np.array(wp_base[5 * k + j]), q_rad=q_all[5 * k + j],
                      contacts_world_m=wp_contacts[5 * k + j], lift_m=wp_lift[5 * k + j])
             for j in range(5)]
        if k > 0:
            w[0] = moves[-1].goal  # the previous shift's goal is this step's start
        for j, kind_j in enumerate(kinds):
            moves.append(Move(index=len(moves), step=k + 1, kind=kind_j,
                              leg=None if kind_j == "shift" else legs[k], start=w[j],
                              goal=w[j + 1]))
    return GaitPlan(kind=kind, robot_name=robot.name, payload_kg=robot.payload_kg,
                    sequence=tuple(sequence), step_length_m=float(step_length_m),
                    lift_height_m=float(np.max(heights)) if n else float(np.max(lift_height_m)),
                    moves=tuple(moves),
                    distance_m=float(distance_m), heading_rad=float(heading_rad))


def check_plan(robot: Robot, plan: GaitPlan, q_ref: np.ndarray | None = None,
               fractions: np.ndarray = CHECK_FRACTIONS) -> list[MoveCheck]:
    """Sample every move of ``plan`` (the simulator's interpolation), solve the IK, and return
    its min SSM and joint-limit violation. Unreachable samples raise GaitPlanningError."""
    q0 = plan.moves[0].start.q_rad if q_ref is None else q_ref
    bases, contacts, lifts = [], [], []
    for mv in plan.moves:
        b, c, h = sample_move(mv, fractions)
        bases.append(b)
        contacts.append(c)
        lifts.append(h)
    base_a = np.concatenate(bases)
    cont_a = np.concatenate(contacts)
    lift_a = np.concatenate(lifts)
    try:
        q = solve_ik(robot, base_a, cont_a, q0)
    except UnreachableError as err:
        raise GaitPlanningError(f"plan {plan.kind}: a move is not executable: {err}") from err
    kin = leg_kinematics(robot, base_a, q, jacobians=False, gravity=False)
    viol = np.maximum(robot.q_min_rad - q, q - robot.q_max_rad).max(axis=1).clip(min=0.0)
    k = len(fractions)
    out = []
    for i in range(len(plan.moves)):
        rows = range(i * k, (i + 1) * k)
        ssm = min(static_stability_margin(kin.contact_world_m[r], lift_a[r] <= 0,
                                          kin.com_world_m[r]) for r in rows)
        out.append(MoveCheck(index=i, min_ssm_m=ssm,
                             limit_violation_rad=float(viol[list(rows)].max())))
    return out
