"""A gait on an inclined plane (thesis §3.3.2, §7.5.4): the ground, the plan on it, its margins.

In: a :class:`Slope` (angle A, uphill heading H in {W} from +x, chassis ``"level"`` or
``"parallel"``), a robot and a flat-ground :class:`~pipeline.gait.skeleton.GaitPlan`
(:func:`~pipeline.gait.reference.plan_reference_gait`). Out: the plan placed on the slope
(:func:`place_on_slope`), per-waypoint leg margins (:func:`leg_margins`), the friction needed in
the slope's frame (:func:`slope_mu_needed`); the NESM-maximising body shift of a stance is
:mod:`pipeline.gait.nesmopt`'s.

The ground is the plane through the origin z = tan(A) (x cos H + y sin H), unit normal
n = (-sin A cos H, -sin A sin H, cos A); uphill u = (cos H, sin H, 0). Gravity stays -z in {W}.

* ``level`` chassis (ATHLETE's practice, §7.3): every point of the flat plan (footfalls, lifted
  tire bottoms, body position) is raised by the plane's height under it, z += tan(A) (p . u):
  footfalls lie on the plane, a lifted tire is its lift height above it, the body keeps its
  commanded height above the ground under its centre and its attitude (level), then is
  lowered by :func:`level_body_drop_m` (the downhill legs must reach further down).
* ``parallel`` chassis: the flat plan is rotated about the horizontal axis z x u through the
  origin by A (uphill up): the body is parallel to the ground at its commanded height along
  the normal, and a lift is along the normal.

The joint angles of every waypoint are solved again (:func:`~pipeline.robot.ik.solve_ik`, the
foot link kept vertical in {W} on ATHLETE-type legs). A waypoint that a leg cannot reach is
kept with that leg flagged (``unreachable``), so the walk is reported move by move (§7.5.4: the
downhill legs of a level chassis reach full extension); a start stance a leg cannot reach, or
that tips (NESM <= 0), raises :class:`~pipeline.gait.errors.SlopeError`.

Leg margins: the reach margin (m) is how much further the leg can extend: on ATHLETE-type legs
thigh + shank minus the hip-pitch-to-ankle distance of the target (the closed form's
reachability test, exact; negative beyond reach); on other legs the same for the knee: the
largest distance from the second-to-last joint to the foot frame over the last joint's range
(:func:`~pipeline.robot.ik_numeric.knee_reach_m`; a quadruped's hip flexion to its foot with
the knee at its straightest) minus that joint's distance (at the solved angles) to the
foot-frame target. The joint-limit margin (rad) is the least distance of any of the leg's
joints to either limit.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from pipeline.errors import UnreachableError
from pipeline.gait.errors import SlopeError
from pipeline.gait.nesm import nesm_batch
from pipeline.gait.skeleton import GaitPlan, Move, Waypoint
from pipeline.robot.ik import (
    ankle_in_hip_frame,
    ankle_targets,
    has_closed_form,
    leg_geometry_table,
    solve_ik,
)
from pipeline.robot.ik_numeric import foot_targets, knee_reach_m, reach_ik
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.robot.rotations import base_rotation

MAX_SLOPE_DEG = 45.0
"""Steepest slope accepted: beyond the 35 deg maximum of lunar and Martian slopes the thesis
quotes (§7.5.4), and beyond what a level or parallel ATHLETE stance can stand on."""
CHASSIS_MODES = ("level", "parallel")
FREE_LIMITS_RAD = 10.0
"""How far the joint limits are lifted for the first, unconstrained IK pass (rad)."""
FULL_EXTENSION_M = 0.01
"""A leg whose reach margin is below this (m) is reported at full extension."""


@dataclass(frozen=True)
class Slope:
    """An inclined ground plane: angle (rad), uphill heading in {W} from +x (rad), chassis."""

    angle_rad: float
    heading_rad: float = 0.0
    chassis: str = "level"

    @classmethod
    def from_degrees(cls, angle_deg: float, heading_deg: float = 0.0,
                     chassis: str = "level") -> Slope:
        """A checked slope from the user's degrees (raises SlopeError, :meth:`check`)."""
        for name, v in (("slope", angle_deg), ("slope heading", heading_deg)):
            if not math.isfinite(v):
                raise SlopeError(f"the {name} must be a finite number of degrees, got {v}")
        s = cls(math.radians(angle_deg), math.radians(heading_deg), chassis)
        s.check()
        return s

    def check(self) -> None:
        """Raise SlopeError for a non-finite or out-of-range angle or an unknown chassis."""
        if not (math.isfinite(self.angle_rad) and math.isfinite(self.heading_rad)):
            raise SlopeError("the slope angle and heading must be finite numbers")
        deg = math.degrees(self.angle_rad)
        if not 0.0 <= deg <= MAX_SLOPE_DEG:
            raise SlopeError(f"slope {deg:g} deg is outside 0..{MAX_SLOPE_DEG:g} deg (give a "
                             "downhill walk as an uphill heading, --slope-heading-deg)")
        if self.chassis not in CHASSIS_MODES:
            raise SlopeError(f"chassis must be one of {', '.join(CHASSIS_MODES)}, got "
                             f"{self.chassis!r}")

    @property
    def uphill(self) -> np.ndarray:
        """(3,) horizontal unit vector up the slope, {W}."""
        return np.array([math.cos(self.heading_rad), math.sin(self.heading_rad), 0.0])

    @property
    def normal(self) -> np.ndarray:
        """(3,) unit normal of the ground, {W}."""
        s = math.sin(self.angle_rad)
        return np.array([-s * self.uphill[0], -s * self.uphill[1], math.cos(self.angle_rad)])

    def height_m(self, points_world_m: np.ndarray) -> np.ndarray:
        """(...,) height (m) of the plane under points (..., 3) (or (..., 2)) in {W}."""
        p = np.asarray(points_world_m, float)
        return math.tan(self.angle_rad) * (p[..., 0] * self.uphill[0] + p[..., 1] * self.uphill[1])

    def rotation(self) -> np.ndarray:
        """(3, 3) rotation taking flat ground to the slope (about z x u by A)."""
        from scipy.spatial.transform import Rotation

        axis = np.cross([0.0, 0.0, 1.0], self.uphill)
        return Rotation.from_rotvec(-self.angle_rad * axis).as_matrix()


def map_points(slope: Slope, points_world_m: np.ndarray) -> np.ndarray:
    """Points (..., 3) of the flat plan placed on the slope (module docstring)."""
    p = np.asarray(points_world_m, float)
    if slope.chassis == "parallel":
        return p @ slope.rotation().T
    out = p.copy()
    out[..., 2] += slope.height_m(p)
    return out


def map_poses(slope: Slope, base_poses: np.ndarray) -> np.ndarray:
    """Body poses (N, 7) of the flat plan placed on the slope (module docstring)."""
    from scipy.spatial.transform import Rotation

    b = np.array(base_poses, float)
    b[:, :3] = map_points(slope, b[:, :3])
    if slope.chassis == "parallel":
        b[:, 3:] = (Rotation.from_matrix(slope.rotation()) * Rotation.from_quat(b[:, 3:])
                    ).as_quat()
    return b


def ik_with_reach(robot: Robot, base_pose: np.ndarray, contacts_world_m: np.ndarray,
                  q_ref_rad: np.ndarray, exact: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (N, J) rad for targets (N, L, 3) and a mask (N, L) of the legs that cannot
    reach theirs (those keep ``q_ref_rad`` (J,)). ATHLETE-type legs: targets beyond thigh +
    shank are flagged from the geometry, the rest solved in one batched call a leg with the
    limits lifted (the nearest branch within the true limits is the answer); the targets left
    by batched calls bisected where they fail. Other legs: every leg of every waypoint in one
    batched numerical IK (:func:`~pipeline.robot.ik_numeric.reach_ik`, restarts included;
    targets beyond the chain's reach are not restarted).
    ``exact`` False (ATHLETE-type legs: a quick screen for searches): a target whose nearest
    branch lies outside the limits is flagged without trying the other branches."""
    n_s = len(contacts_world_m)
    base = np.broadcast_to(np.asarray(base_pose, float), (n_s, 7))
    if not has_closed_form(robot):
        return reach_ik(robot, base, contacts_world_m, q_ref_rad)
    q = np.tile(np.asarray(q_ref_rad, float), (n_s, 1))
    bad = np.zeros((n_s, robot.n_legs), bool)

    def solve(leg: int, rows: np.ndarray) -> None:
        sl = robot.leg_slice(leg)
        try:
            q[rows, sl] = solve_ik(robot, base[rows], contacts_world_m[rows], q_ref_rad,
                                   legs=(leg,))[:, sl]
        except UnreachableError:
            if len(rows) == 1:
                bad[rows[0], leg - 1] = True
                return
            half = len(rows) // 2  # bisect: a few failing samples cost O(log N) calls each
            solve(leg, rows[:half])
            solve(leg, rows[half:])

    # ATHLETE-type legs: beyond thigh + shank no IK call is needed to know; within reach,
    # the nearest branch with the limits lifted is the answer wherever it lies within the
    # true limits (a branch within them exists); only the others are solved again within them
    todo = np.ones((n_s, robot.n_legs), bool)
    far = leg_margins(robot, base, q, contacts_world_m)[0] < -1e-9
    free = dataclasses.replace(robot, q_min_rad=robot.q_min_rad - FREE_LIMITS_RAD,
                               q_max_rad=robot.q_max_rad + FREE_LIMITS_RAD)
    n = robot.joints_per_leg
    for leg in range(1, robot.n_legs + 1):
        rows = np.flatnonzero(~far[:, leg - 1])
        if not len(rows):
            continue
        sl = robot.leg_slice(leg)
        q_free = solve_ik(free, base[rows], contacts_world_m[rows], q_ref_rad,
                          legs=(leg,))[:, sl]
        lo, hi = robot.q_min_rad[sl], robot.q_max_rad[sl]
        inside = ((q_free >= lo - 1e-9) & (q_free <= hi + 1e-9)).sum(axis=1) == n
        q[rows[inside], sl] = np.clip(q_free[inside], lo, hi)
        todo[rows[inside], leg - 1] = False
    bad |= far
    todo &= ~far
    if not exact:
        return q, bad | todo
    for leg in range(1, robot.n_legs + 1):
        rows = np.flatnonzero(todo[:, leg - 1])
        if len(rows):
            solve(leg, rows)
    return q, bad


@dataclass(frozen=True)
class SlopePlan:
    """A plan on a slope: the plan, the slope and the legs that cannot reach (W, L) at each of
    its waypoints (:meth:`~pipeline.gait.skeleton.GaitPlan.waypoints` order); ``body_drop_m``:
    how far a level chassis was lowered (:func:`level_body_drop_m`)."""

    plan: GaitPlan
    slope: Slope
    unreachable: np.ndarray
    body_drop_m: float = 0.0


def place_on_slope(robot: Robot, plan: GaitPlan, slope: Slope) -> SlopePlan:
    """``plan`` (flat ground) placed on ``slope`` (module docstring); raises SlopeError if a
    leg cannot reach its footfall at the start or the start stance tips (NESM <= 0)."""
    slope.check()
    wps = plan.waypoints()
    bases = map_poses(slope, np.array([w.base_pose for w in wps]))
    contacts = map_points(slope, np.array([w.contacts_world_m for w in wps]))
    q_ref = wps[0].q_rad
    drop = 0.0
    if slope.chassis == "level" and slope.angle_rad > 0:
        drop = level_body_drop_m(robot, bases, contacts, q_ref)
        bases[:, 2] -= drop
    q, bad = ik_with_reach(robot, bases, contacts, q_ref)
    deg = math.degrees(slope.angle_rad)
    if bad[0].any():
        legs = ", ".join(str(i + 1) for i in np.flatnonzero(bad[0]))
        raise SlopeError(f"on a {deg:g} deg slope with a {slope.chassis} chassis leg(s) {legs} "
                         "cannot reach the ground at the start: try a gentler slope"
                         + (" or --chassis parallel" if slope.chassis == "level" else ""))
    start_nesm = stance_nesm(robot, bases[:1], q[:1], contacts[:1], wps[0].lift_m[None] <= 0)
    if not start_nesm[0] > 0:
        raise SlopeError(f"the robot cannot stand on a {deg:g} deg slope with a {slope.chassis} "
                         f"chassis: the start stance's NESM is {start_nesm[0]:.3f} m <= 0")
    new = [Waypoint(base_pose=bases[i], q_rad=q[i], contacts_world_m=contacts[i],
                    lift_m=w.lift_m) for i, w in enumerate(wps)]
    moves = tuple(Move(index=m.index, step=m.step, kind=m.kind, leg=m.leg, start=new[i],
                       goal=new[i + 1]) for i, m in enumerate(plan.moves))
    return SlopePlan(plan=dataclasses.replace(plan, moves=moves), slope=slope, unreachable=bad,
                     body_drop_m=drop)


def level_body_drop_m(robot: Robot, bases: np.ndarray, contacts_world_m: np.ndarray,
                      q_ref_rad: np.ndarray, n_grid: int = 10) -> float:
    """How far (m) to lower a level chassis on a slope, the same at every waypoint (poses
    (W, 7), targets (W, L, 3)): the drop with the fewest waypoints (the start and every
    fourth) a leg cannot reach, then (ATHLETE-type legs; other legs: the smallest drop) the
    largest least reach margin at the start, over a grid from raising by 10 % to lowering by
    45 % of the start body height above its lowest foot: the downhill legs extend, the uphill
    ones fold (§7.5.4). Every grid drop is solved in one batch."""
    pick = np.unique(np.r_[0, np.arange(1, len(bases), 4)])  # the start and every 4th
    bases, contacts_world_m = bases[pick], contacts_world_m[pick]
    height = float(bases[0, 2] - contacts_world_m[0, :, 2].min())
    drops = np.linspace(-0.10 * height, 0.45 * height, n_grid)
    n_w = len(bases)
    b = np.tile(bases, (n_grid, 1))
    b[:, 2] -= np.repeat(drops, n_w)
    c = np.ascontiguousarray(np.tile(contacts_world_m, (n_grid, 1, 1)))
    q, bad = ik_with_reach(robot, b, c, q_ref_rad, exact=False)
    reach, _ = leg_margins(robot, b[::n_w], q[::n_w], c[::n_w])
    n_bad = bad.any(axis=1).reshape(n_grid, n_w).sum(axis=1)
    score = np.where(bad[::n_w].any(axis=1), -np.inf, reach.min(axis=1))
    if not has_closed_form(robot):  # the smallest drop among those with the fewest
        score = -np.abs(drops)  # unreachable: a crouching leg's knee torques grow
    order = np.lexsort((-score, n_bad))
    return float(drops[order[0]])


def stance_nesm(robot: Robot, base_pose: np.ndarray, q_rad: np.ndarray,
                contacts_world_m: np.ndarray, loaded: np.ndarray) -> np.ndarray:
    """NESM (N,) m of stances: the CoM from the kinematics at (N, 7) poses and (N, J) angles,
    the contacts (N, L, 3) given (:func:`pipeline.gait.nesm.nesm_batch`)."""
    kin = leg_kinematics(robot, base_pose, q_rad, jacobians=False, gravity=False)
    return nesm_batch(contacts_world_m, loaded, kin.com_world_m)


def leg_margins(robot: Robot, base_pose: np.ndarray, q_rad: np.ndarray,
                contacts_world_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(reach margin (N, L) m, joint-limit margin (N, L) rad) of N waypoints with targets
    (N, L, 3) {W} (module docstring)."""
    n_s, n_legs, n = len(base_pose), robot.n_legs, robot.joints_per_leg
    q = np.asarray(q_rad, float).reshape(n_s, n_legs, n)
    lo = robot.q_min_rad.reshape(n_legs, n)
    hi = robot.q_max_rad.reshape(n_legs, n)
    limit = np.minimum(q - lo, hi - q).min(axis=2)
    targets = np.asarray(contacts_world_m, float).reshape(n_s * n_legs, 3)
    legs = np.tile(np.arange(n_legs), n_s)
    pose = np.repeat(np.asarray(base_pose, float), n_legs, axis=0)
    r_b = base_rotation(pose)
    if has_closed_form(robot):
        geo = leg_geometry_table(robot)[legs]
        ankle_b = np.einsum("nji,nj->ni", r_b, ankle_targets(robot, targets, legs) - pose[:, :3])
        a = ankle_in_hip_frame(robot, legs, ankle_b)
        span = np.hypot(np.hypot(a[:, 0], a[:, 1]) - geo[:, 0], a[:, 2] - geo[:, 1])
        reach = geo[:, 2] + geo[:, 3] - span
    else:
        kin = leg_kinematics(robot, base_pose, q.reshape(n_s, -1), jacobians=False,
                             gravity=False, frames=True)
        origins = kin.joint_origin_world_m
        assert origins is not None  # frames=True
        knee = origins[:, :, max(n - 2, 0)].reshape(n_s * n_legs, 3)
        span = np.linalg.norm(foot_targets(robot, targets) - knee, axis=1)
        reach = knee_reach_m(robot)[legs] - span
    return reach.reshape(n_s, n_legs), limit


def slope_mu_needed(forces_world_n: np.ndarray, loaded: np.ndarray, slope: Slope) -> np.ndarray:
    """Friction coefficient needed (M,): max over loaded feet of |f_t| / f_n with f_n = f . n
    along the slope's normal and f_t the rest (forces (M, L, 3) N, ground on robot, {W});
    inf where a loaded foot pulls (f_n <= 0), NaN with no loaded foot."""
    f = np.asarray(forces_world_n, float)
    f_n = f @ slope.normal
    f_t = np.linalg.norm(f - f_n[..., None] * slope.normal, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        mu = np.where(f_n > 1e-9, f_t / f_n, np.inf)
    mu = np.where(loaded, mu, -np.inf).max(axis=-1)
    return np.where(np.asarray(loaded).any(axis=-1), mu, np.nan)
