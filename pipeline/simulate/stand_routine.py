"""The spring-calibration routine of any legged robot (thesis section 2.5), from its stand.

In: a :class:`~pipeline.robot.model.Robot` with L >= 4 legs and its ``[stand]`` pose, and the
routine's relative amplitudes. Out: a :class:`~pipeline.gait.skeleton.GaitPlan` of kind
``"calibration"`` (the same moves as ATHLETE's routine of
:mod:`pipeline.simulate.calibration_routine`: ``shift`` of the body with every foot planted,
``lift`` / ``plant`` of one foot), every waypoint solved by the robot's IK and checked
statically stable.

The routine, from the stand (:func:`pipeline.robot.poses.stand_pose`: the ``[stand]`` angles
with the body level, its lowest foot on the ground z = 0; the feet of
:func:`~pipeline.robot.poses.symmetric_footprint` planted):
  1. symmetric poses: body down and up by ``height_fraction`` x the stand height h (the base
     origin's height), back to the stand;
  2. asymmetric poses: body shifted by +-``shift_fraction`` x m0 along x and along y (m0 the
     stand's static stability margin, the distance from the centre of mass to the nearest
     edge of the support polygon, thesis 3.3.1), rolled and pitched by ``tilt_deg``, each
     followed by the return to the stand;
  3. single-foot lifts, each foot in turn: where the other feet's support polygon leaves the
     centre of mass less than the minimum margin m_min = ``margin_fraction`` x r (r that
     polygon's largest possible margin, the radius of its largest inscribed circle; a
     quadruped's support triangle), the body first shifts horizontally until the centre of
     mass sits on the segment from where it is towards that circle's centre with margin
     m_min (the shift iterated on the true centre of mass: the legs move with the body; aimed
     higher when the lifted leg's own motion would take margin off); then the foot lifts by
     ``lift_fraction`` x h, is planted again, and the body shifts back.
ATHLETE's routine has the same proportions (0.15 m of 2.0 m, 0.10 m lifts of 2.0 m, 3 deg);
its shifts are 0.11 of its stand margin 1.39 m, ours 0.25 (a quadruped's footprint is small,
so its tilt per shift is too). Every pose is one the robot can stand in: a waypoint whose
margin is below m_min (or whose IK fails) raises :class:`~pipeline.simulate.errors.
PlanExecutionError` naming it.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from pipeline.errors import UnreachableError
from pipeline.gait.skeleton import GaitPlan, Move, Waypoint
from pipeline.gait.stability import convex_hull_ccw, static_stability_margin
from pipeline.robot.ik import solve_ik
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.robot.poses import driving_pose, symmetric_footprint
from pipeline.robot.rotations import pose_from_rpy
from pipeline.simulate.calibration_routine import CALIBRATION_KIND
from pipeline.simulate.errors import PlanExecutionError

HEIGHT_FRACTION = 0.075
"""Body down / up by this fraction of the stand height (ATHLETE: 0.15 m of 2.0 m)."""
SHIFT_FRACTION = 0.25
"""Body shifts along x and y by this fraction of the stand's stability margin."""
TILT_DEG = 3.0
"""Roll and pitch of the asymmetric poses, deg (ATHLETE's)."""
LIFT_FRACTION = 0.1
"""Single-foot lift height as a fraction of the stand height (ATHLETE: 0.10 m of 2.0 m)."""
MARGIN_FRACTION = 0.4
"""Minimum stability margin during a lift, as a fraction of the support polygon's largest
possible margin (its inscribed circle's radius)."""
SHIFT_ITERATIONS = 6
"""Corrections of a body shift on the true centre of mass (converges geometrically)."""
LIFT_MARGIN_TRIES = 4
"""Shifts tried per lift: each aims higher by what the lifted leg's own motion took off."""
MARGIN_STEP_M = 1e-4
"""Extra margin (m) of each new try."""


def _solve(robot: Robot, pose: np.ndarray, contacts: np.ndarray, q_ref: np.ndarray,
           what: str) -> Waypoint:
    """The waypoint at ``pose`` (7,) with feet at ``contacts`` (L, 3) {W}, IK from ``q_ref``."""
    try:
        q = solve_ik(robot, pose, contacts[None], q_ref)[0]
    except UnreachableError as err:
        raise PlanExecutionError(f"calibration routine of {robot.name}: {what} is out of "
                                 f"reach ({err}); use smaller amplitudes") from err
    return Waypoint(base_pose=pose.copy(), q_rad=q, contacts_world_m=contacts.copy(),
                    lift_m=np.maximum(contacts[:, 2], 0.0))


def _com_xy(robot: Robot, w: Waypoint) -> np.ndarray:
    kin = leg_kinematics(robot, w.base_pose[None], w.q_rad[None], jacobians=False,
                         gravity=False)
    return np.asarray(kin.com_world_m[0, :2])


def inscribed_centre(points_xy: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre (2,) and radius (m) of the largest circle inside the convex hull of the points
    (K, 2): the point of largest static stability margin (a linear programme over the hull's
    edges, solved with scipy's HiGHS)."""
    hull = points_xy[convex_hull_ccw(points_xy)]
    edge = np.roll(hull, -1, axis=0) - hull
    inward = np.stack([-edge[:, 1], edge[:, 0]], axis=1)
    inward /= np.linalg.norm(inward, axis=1, keepdims=True)
    # maximise r subject to inward . (c - a) >= r on every edge
    a_ub = np.concatenate([-inward, np.ones((len(hull), 1))], axis=1)
    b_ub = -np.einsum("hi,hi->h", inward, hull)
    res = linprog([0.0, 0.0, -1.0], A_ub=a_ub, b_ub=b_ub, bounds=[(None, None)] * 3,
                  method="highs")
    return np.asarray(res.x[:2]), float(res.x[2])


def _margin(feet: np.ndarray, support: np.ndarray, com_xy: np.ndarray) -> float:
    return static_stability_margin(feet, support, np.r_[com_xy, 0.0])


def _lift_target(feet: np.ndarray, support: np.ndarray, com_xy: np.ndarray,
                 min_margin_m: float, centre_xy: np.ndarray) -> np.ndarray:
    """The point nearest ``com_xy`` on the segment to ``centre_xy`` with margin
    ``min_margin_m`` over the ``support`` feet (bisection: the margin is concave along it)."""
    if _margin(feet, support, com_xy) >= min_margin_m:
        return com_xy
    lo, hi = 0.0, 1.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if _margin(feet, support, com_xy + mid * (centre_xy - com_xy)) >= min_margin_m:
            hi = mid
        else:
            lo = mid
    return com_xy + hi * (centre_xy - com_xy)


def _shifted(robot: Robot, start: Waypoint, target_xy: np.ndarray, what: str) -> Waypoint:
    """The body shifted horizontally (feet planted) until the centre of mass is at
    ``target_xy`` (2,) m, iterated on the true centre of mass."""
    w = start
    for _ in range(SHIFT_ITERATIONS):
        err = target_xy - _com_xy(robot, w)
        if np.linalg.norm(err) < 1e-5:
            break
        pose = w.base_pose.copy()
        pose[:2] += err
        w = _solve(robot, pose, start.contacts_world_m, w.q_rad, what)
    return w


def stand_calibration_plan(robot: Robot, *, height_fraction: float = HEIGHT_FRACTION,
                           shift_fraction: float = SHIFT_FRACTION, tilt_deg: float = TILT_DEG,
                           lift_fraction: float = LIFT_FRACTION,
                           margin_fraction: float = MARGIN_FRACTION,
                           legs: tuple[int, ...] | None = None, asymmetric: bool = True
                           ) -> GaitPlan:
    """The calibration routine of ``robot`` from its stand (module docstring).

    ``legs``: the feet lifted in part 3, in order (None: every foot; ``()``: none);
    ``asymmetric=False`` keeps only the symmetric poses of part 1."""
    base0, q0 = driving_pose(robot)
    feet = symmetric_footprint(robot)
    stand = _solve(robot, base0, feet, q0, "the stand")
    h = float(base0[2])
    every = np.ones(robot.n_legs, dtype=bool)
    m0 = _margin(feet, every, _com_xy(robot, stand))
    if not m0 > 0:
        raise PlanExecutionError(f"calibration routine of {robot.name}: the centre of mass of "
                                 "the stand is outside its support polygon")
    moves: list[Move] = []
    current = stand

    def add(kind: str, leg: int | None, goal: Waypoint, step: int) -> None:
        nonlocal current
        moves.append(Move(index=len(moves), step=step, kind=kind,  # type: ignore[arg-type]
                          leg=leg, start=current, goal=goal))
        current = goal

    dz, d, tilt = height_fraction * h, shift_fraction * m0, np.deg2rad(tilt_deg)
    specs = [("low", [0, 0, -dz], [0, 0, 0]), ("high", [0, 0, dz], [0, 0, 0])]
    if asymmetric:
        specs += [("shift +x", [d, 0, 0], [0, 0, 0]), ("shift -x", [-d, 0, 0], [0, 0, 0]),
                  ("shift +y", [0, d, 0], [0, 0, 0]), ("shift -y", [0, -d, 0], [0, 0, 0]),
                  ("roll", [0, 0, 0], [tilt, 0, 0]), ("pitch", [0, 0, 0], [0, tilt, 0])]
    for k, (name, dxyz, rpy) in enumerate(specs):
        pose = pose_from_rpy(base0[:3] + np.array(dxyz, float), np.array(rpy, float))[0]
        add("shift", None, _solve(robot, pose, feet, current.q_rad, f"the {name} pose"), 0)
        if k >= 1:  # low -> high directly, as ATHLETE's routine; back to the stand after each
            add("shift", None, _solve(robot, base0, feet, current.q_rad, "the stand"), 0)
    lifted_legs = tuple(range(1, robot.n_legs + 1)) if legs is None else tuple(legs)
    for leg in lifted_legs:
        support = every.copy()
        support[leg - 1] = False
        centre, radius = inscribed_centre(feet[support, :2])
        m_min = margin_fraction * radius
        up = feet.copy()
        up[leg - 1, 2] = lift_fraction * h
        wanted = m_min
        for _ in range(LIFT_MARGIN_TRIES):  # the lifted leg moves the CoM too: aim higher
            target = _lift_target(feet, support, _com_xy(robot, stand), wanted, centre)
            shifted = _shifted(robot, stand, target,
                               f"the body shift before lifting foot {leg}")
            lifted = _solve(robot, shifted.base_pose, up, shifted.q_rad, f"foot {leg} lifted")
            margin = min(_margin(feet, support, _com_xy(robot, w)) for w in (shifted, lifted))
            if margin >= m_min:
                break
            wanted = min(wanted + (m_min - margin) + MARGIN_STEP_M, radius)
        if margin < m_min - 1e-6:
            raise PlanExecutionError(
                f"calibration routine of {robot.name}: with foot {leg} lifted the centre of "
                f"mass keeps only {margin * 1e3:.1f} mm of stability margin (minimum "
                f"{m_min * 1e3:.1f} mm)")
        if shifted is not stand:
            add("shift", None, shifted, leg)
        add("lift", leg, lifted, leg)
        add("plant", leg, _solve(robot, shifted.base_pose, feet, current.q_rad,
                                 f"foot {leg} planted"), leg)
        if shifted is not stand:
            add("shift", None, _solve(robot, base0, feet, current.q_rad, "the stand"), leg)
    return GaitPlan(kind=CALIBRATION_KIND, robot_name=robot.name, payload_kg=robot.payload_kg,
                    sequence=lifted_legs, step_length_m=0.0, lift_height_m=lift_fraction * h,
                    moves=tuple(moves))
