"""Standard poses of a robot: ATHLETE's driving pose, and the standing pose of any robot.

In: a :class:`~pipeline.robot.model.Robot`. Out: base pose (7,) (x y z qx qy qz qw of {R} in
{W}, m) and joint angles (J,) rad of the standard pose (:func:`driving_pose`; for a robot
without ATHLETE-type legs its robot file's ``[stand]`` pose, :func:`stand_pose`), its contact
points (L, 3) {W} m on flat ground z = 0 (:func:`symmetric_footprint`) and the hip azimuths.

The standard driving pose of ATHLETE-type legs (our choice; the link geometry is assumed,
so the thesis' exact pose cannot be reproduced): chassis level, its reference plane (the
hip-yaw plane) 2.0 m above flat ground, every hip yaw at 0 (legs radial), every contact point
on the ground at 1.60 m from the chassis centre along its leg's azimuth, foot links vertical
(the IK policy), knee and ankle roll 0. For ATHLETE this gives, on every leg,

    HY 0.0 deg, HP 59.7 deg, KP 70.9 deg, KR 0.0 deg, AP -40.6 deg, AR 0.0 deg,

well inside Table 2.1's limits. With weight/6 = 1463 N on each foot the critical joint is the
knee pitch at 0.389 tau_max (the thesis' symmetric pose: 0.391, also knee pitch).

The standing pose of any robot: the ``[stand]`` joint angles, the chassis level ({R} axes
along {W}'s) above the origin, at the height that puts the lowest contact point (foot frame
minus the foot radius along z) at z = 0. Every contact point must then lie on that plane
within STAND_PLANE_TOL_M, or the robot would not stand on flat ground on all its feet.
"""

from __future__ import annotations

import numpy as np

from pipeline.errors import RobotModelError
from pipeline.robot.ik import has_closed_form, numeric_reference, solve_ik
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot

DRIVING_HEIGHT_M = 2.0
DRIVING_FOOT_RADIUS_M = 1.60
STAND_PLANE_TOL_M = 1e-3
"""Largest height (m) of a ``[stand]`` contact point above the lowest one."""
_BRANCH_HINT = np.array([0.0, 1.0, 1.2, 0.0, -0.6, 0.0])


def hip_azimuths_rad(robot: Robot) -> np.ndarray:
    """(L,) azimuth of each leg's first joint (hip) about the chassis centre ({R} origin), rad,
    from the first joint's placement in {R}: any robot."""
    pos = robot.placement_pos_m[:, 0]
    return np.arctan2(pos[:, 1], pos[:, 0])


def stand_pose(robot: Robot, stand_q_rad: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
    """The standing pose ``(base_pose (7,), q (J,) rad)`` (module docstring) of the angles
    ``stand_q_rad`` (J,) rad, default the robot file's ``[stand]`` (``robot.stand_q_rad``).
    Raises RobotModelError naming the legs whose contact points are not on the plane of the
    lowest one within STAND_PLANE_TOL_M."""
    q = numeric_reference(robot) if stand_q_rad is None else np.asarray(stand_q_rad, float)
    if q.shape != (robot.n_joints,) or not np.all(np.isfinite(q)):
        raise RobotModelError(f"{robot.name}: the stand pose needs {robot.n_joints} finite "
                              f"joint angles, got shape {q.shape}")
    level = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    z = leg_kinematics(robot, level, q, jacobians=False, gravity=False).contact_world_m[0, :, 2]
    high = z - z.min() > STAND_PLANE_TOL_M
    if high.any():
        legs = ", ".join(f"{robot.leg_names[i]} {1e3 * (z[i] - z.min()):.1f} mm"
                         for i in np.flatnonzero(high))
        raise RobotModelError(
            f"{robot.name}: the [stand] pose does not put every foot on one horizontal plane "
            f"(tolerance {1e3 * STAND_PLANE_TOL_M:g} mm); above the lowest foot: {legs}; "
            "give [stand] angles with every foot at the same height")
    base = level.copy()
    base[2] = -float(z.min())
    return base, q.copy()


def symmetric_footprint(robot: Robot, radius_m: float | None = None,
                        centre_world_m: np.ndarray | None = None) -> np.ndarray:
    """(L, 3) contact points on flat ground (z = 0) around ``centre_world_m`` (3,) (default
    the origin): ATHLETE-type legs at ``radius_m`` (default DRIVING_FOOT_RADIUS_M) along each
    hip azimuth; other robots the stand pose's contact points (:func:`stand_pose`), or, with
    ``radius_m``, points at that distance along each stand contact point's azimuth."""
    c = np.zeros(3) if centre_world_m is None else np.asarray(centre_world_m, float)
    if has_closed_form(robot):
        az = hip_azimuths_rad(robot)
        radius = DRIVING_FOOT_RADIUS_M if radius_m is None else radius_m
        pts = np.stack([radius * np.cos(az), radius * np.sin(az), np.zeros_like(az)], axis=1)
    else:
        base, q = stand_pose(robot)
        pts = leg_kinematics(robot, base, q, jacobians=False, gravity=False).contact_world_m[0]
        pts[:, 2] = 0.0
        if radius_m is not None:
            az = np.arctan2(pts[:, 1], pts[:, 0])
            pts[:, 0], pts[:, 1] = radius_m * np.cos(az), radius_m * np.sin(az)
    pts[:, :2] += c[:2]
    return pts


def driving_pose(robot: Robot, height_m: float | None = None,
                 foot_radius_m: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The standard pose ``(base_pose (7,), q (J,) rad)``: for ATHLETE-type legs the driving
    pose (module docstring; ``height_m`` default DRIVING_HEIGHT_M, ``foot_radius_m`` default
    DRIVING_FOOT_RADIUS_M); for other robots the stand pose (:func:`stand_pose`), or, with
    ``height_m`` or ``foot_radius_m``, the chassis moved to that height and the feet to
    :func:`symmetric_footprint` at that radius, solved by the IK from the stand angles."""
    if has_closed_form(robot):
        height = DRIVING_HEIGHT_M if height_m is None else height_m
        radius = DRIVING_FOOT_RADIUS_M if foot_radius_m is None else foot_radius_m
        base = np.array([0.0, 0.0, height, 0.0, 0.0, 0.0, 1.0])
        q_ref = np.tile(_BRANCH_HINT, robot.n_legs)
        q = solve_ik(robot, base, symmetric_footprint(robot, radius)[None], q_ref)
        return base, q[0]
    base, q_stand = stand_pose(robot)
    if height_m is None and foot_radius_m is None:
        return base, q_stand
    if height_m is not None:
        base[2] = height_m
    feet = symmetric_footprint(robot, foot_radius_m)
    return base, solve_ik(robot, base, feet[None], q_stand)[0]
