"""Default gait parameters of a robot: ATHLETE's thesis numbers, or scaled to the robot's size.

In: a :class:`~pipeline.robot.model.Robot` (its sizes are measured in its stand,
:func:`pipeline.robot.poses.driving_pose`: the ``[stand]`` pose for any robot but ATHLETE, so
the defaults are the robot's, whatever pose a walk starts from). Out: :class:`GaitDefaults`
(m, SI): stride, lift height, stance outset, distance, the minimum static stability margin
(§3.3.1) and the body schedule (:mod:`pipeline.gait.reference`).

The shipped ATHLETE (``robot.is_default``) keeps the thesis scenario's numbers, bit for bit:
stride 0.9524 m, lift 0.15 m, stance outset 0.20 m, 5 m, the reverse wave with a body shift
after every step and SSM > 0 (a hexapod on five feet is statically stable without shifting
into the next support polygon first).

Any other robot: sizes from its start pose (the rule, documented in the README):

* leg length l = mean over legs of the distance from the hip (the leg's first joint) to its
  contact point;
* footprint radius r = mean horizontal distance of the contact points from their centroid;
* stride lambda = l / 2 (every foot then moves from l/4 ahead of its nominal footfall to l/4
  behind it, relative to the body, at most ~14 deg of hip swing at the stand height);
* lift height 0.15 l (the tire clearance of a step);
* stance outset 0: the feet keep the stand's footprint, the one the robot file chose
  (ATHLETE's 0.20 m outset exists for its hip-yaw reach, :mod:`pipeline.gait.reference`;
  on ANYmal C an outset of r/8 puts the left feet beyond their HAA limits);
* distance 5.25 lambda (the thesis' 5 m in ATHLETE strides);
* minimum SSM r / 10 (0.04 m for the shipped quadruped's 0.42 m footprint), held at every
  sample of every step: with one leg of four in the air a quadruped is statically stable only
  while the CoM projection lies inside the triangle of the other three, so
* the wave gait (for L = 4 the lateral-sequence crawl, :mod:`pipeline.gait.formula`) with the
  body shifted into the next support polygon *before each lift* (:mod:`pipeline.gait.crawl`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from pipeline.gait.formula import GaitKind
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.robot.poses import driving_pose
from pipeline.robot.rotations import base_rotation

BodySchedule = Literal["after_step", "before_lift"]

ATHLETE_STEP_LENGTH_M = 6.0 * 5.0 / 31.5
"""0.9524 m: 5 m in 34 steps with the first-cycle ramp (:mod:`pipeline.gait.reference`)."""
ATHLETE_LIFT_HEIGHT_M = 0.15
ATHLETE_STANCE_OUTSET_M = 0.20
ATHLETE_DISTANCE_M = 5.0
STRIDE_PER_LEG_LENGTH = 0.5
LIFT_PER_LEG_LENGTH = 0.15
DISTANCE_PER_STRIDE = ATHLETE_DISTANCE_M / ATHLETE_STEP_LENGTH_M
MIN_SSM_PER_FOOTPRINT = 0.10


@dataclass(frozen=True)
class GaitDefaults:
    """Default gait parameters (module docstring): m, and the sequence kind and schedule."""

    step_length_m: float
    lift_height_m: float
    stance_outset_m: float
    distance_m: float
    min_ssm_m: float
    kind: GaitKind
    body_schedule: BodySchedule
    leg_length_m: float = float("nan")
    footprint_radius_m: float = float("nan")


ATHLETE_DEFAULTS = GaitDefaults(
    step_length_m=ATHLETE_STEP_LENGTH_M, lift_height_m=ATHLETE_LIFT_HEIGHT_M,
    stance_outset_m=ATHLETE_STANCE_OUTSET_M, distance_m=ATHLETE_DISTANCE_M, min_ssm_m=0.0,
    kind="reverse_wave", body_schedule="after_step")


def robot_size(robot: Robot, base_pose: np.ndarray, q_rad: np.ndarray) -> tuple[float, float]:
    """(leg length l, footprint radius r), m, at the pose ``base_pose`` (7,), ``q_rad`` (J,)
    (module docstring)."""
    base = np.asarray(base_pose, float)
    kin = leg_kinematics(robot, base[None], np.asarray(q_rad, float)[None], jacobians=False,
                         gravity=False)
    contact = kin.contact_world_m[0]
    hips = base[:3] + robot.placement_pos_m[:, 0] @ base_rotation(base[None])[0].T
    leg = float(np.linalg.norm(contact - hips, axis=1).mean())
    xy = contact[:, :2]
    foot = float(np.linalg.norm(xy - xy.mean(axis=0), axis=1).mean())
    return leg, foot


def gait_defaults(robot: Robot) -> GaitDefaults:
    """The default gait parameters of ``robot`` (module docstring)."""
    if robot.is_default:
        return ATHLETE_DEFAULTS
    leg, foot = robot_size(robot, *driving_pose(robot))
    stride = STRIDE_PER_LEG_LENGTH * leg
    return GaitDefaults(step_length_m=stride, lift_height_m=LIFT_PER_LEG_LENGTH * leg,
                        stance_outset_m=0.0,
                        distance_m=DISTANCE_PER_STRIDE * stride,
                        min_ssm_m=MIN_SSM_PER_FOOTPRINT * foot, kind="wave",
                        body_schedule="before_lift", leg_length_m=leg,
                        footprint_radius_m=foot)


ATHLETE_SWAY_MIN_SSM_M = 0.05
"""The sway optimiser's margin on ATHLETE (its thesis-scenario numbers are made with it)."""


def sway_min_ssm_m(robot: Robot) -> float:
    """The minimum SSM (m) the sway optimiser keeps (§4.4, eq. 4.8 ff.): ATHLETE's 0.05 m, any
    other robot the reference planner's own margin (so the reference pose of every step is
    feasible for the optimiser, which starts from it)."""
    return ATHLETE_SWAY_MIN_SSM_M if robot.is_default else gait_defaults(robot).min_ssm_m
