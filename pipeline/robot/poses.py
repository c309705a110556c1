"""Standard poses of the default robot.

In: a :class:`~pipeline.robot.model.Robot` (ATHLETE-type legs). Out: base pose (7,) and joint
angles (J,) of the standard driving pose.

The standard driving pose (our choice; the link geometry is assumed, so the thesis' exact
pose cannot be reproduced): chassis level, its reference plane (the hip-yaw plane) 2.0 m
above flat ground, every hip yaw at 0 (legs radial), every contact point on the ground at
1.60 m from the chassis centre along its leg's azimuth, foot links vertical (the IK policy),
knee and ankle roll 0. For ATHLETE this gives, on every leg,

    HY 0.0 deg, HP 59.7 deg, KP 70.9 deg, KR 0.0 deg, AP -40.6 deg, AR 0.0 deg,

well inside Table 2.1's limits. With weight/6 = 1463 N on each foot the critical joint is the
knee pitch at 0.389 tau_max (the thesis' symmetric pose: 0.391, also knee pitch).
"""

from __future__ import annotations

import numpy as np

from pipeline.robot.ik import solve_ik
from pipeline.robot.model import Robot

DRIVING_HEIGHT_M = 2.0
DRIVING_FOOT_RADIUS_M = 1.60
_BRANCH_HINT = np.array([0.0, 1.0, 1.2, 0.0, -0.6, 0.0])


def hip_azimuths_rad(robot: Robot) -> np.ndarray:
    """(L,) azimuth of each leg's hip-yaw axis about the chassis centre, rad."""
    pos = robot.placement_pos_m[:, 0]
    return np.arctan2(pos[:, 1], pos[:, 0])


def symmetric_footprint(robot: Robot, radius_m: float = DRIVING_FOOT_RADIUS_M,
                        centre_world_m: np.ndarray | None = None) -> np.ndarray:
    """(L, 3) contact points on flat ground (z = 0) at ``radius_m`` along each hip azimuth."""
    az = hip_azimuths_rad(robot)
    c = np.zeros(3) if centre_world_m is None else np.asarray(centre_world_m, float)
    pts = np.stack([radius_m * np.cos(az), radius_m * np.sin(az), np.zeros_like(az)], axis=1)
    pts[:, :2] += c[:2]
    return pts


def driving_pose(robot: Robot, height_m: float = DRIVING_HEIGHT_M,
                 foot_radius_m: float = DRIVING_FOOT_RADIUS_M) -> tuple[np.ndarray, np.ndarray]:
    """The standard driving pose: ``(base_pose (7,), q (J,) rad)`` (see module docstring)."""
    base = np.array([0.0, 0.0, height_m, 0.0, 0.0, 0.0, 1.0])
    q_ref = np.tile(_BRANCH_HINT, robot.n_legs)
    q = solve_ik(robot, base, symmetric_footprint(robot, foot_radius_m)[None], q_ref)
    return base, q[0]
