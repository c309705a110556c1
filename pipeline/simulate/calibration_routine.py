"""ATHLETE's spring-calibration routine (thesis section 2.5): symmetric and asymmetric poses
and single-leg lifts, each held still, expressed as a gait plan the simulator executes (any
other robot's routine, from its stand: :mod:`pipeline.simulate.stand_routine`).

In: a :class:`~pipeline.robot.model.Robot` (ATHLETE-type legs) and routine parameters.
Out: a :class:`~pipeline.gait.skeleton.GaitPlan` of kind ``"calibration"`` whose moves are
``shift`` (the body moves, all feet stay planted) and ``lift`` / ``plant`` of one foot.

The routine, from the standard driving pose (feet on the 1.60 m circle, chassis 2.0 m high):
  1. symmetric poses: chassis at 2.0 - dh and 2.0 + dh m, back to 2.0 m;
  2. asymmetric poses: body shifted by +-dxy along x and along y, rolled and pitched by
     +tilt, each followed by the return to the symmetric pose;
  3. single-leg lifts: each foot 1..6 in turn lifted by ``lift_m`` and set down again.
The simulator holds every pose for ``calibration_hold_s``; calibration Range readings
(corner heights, tire compressions) are taken only while it holds still.

Every number is a parameter, so runs other than the default routine can be built (other
standing heights ``height_m`` and footprints ``foot_radius_m``, other shifts and tilts, no
asymmetric poses, lifts of some feet only, or an explicit list of body poses): the
defaults reproduce the routine above exactly.
"""

from __future__ import annotations

import numpy as np

from pipeline.gait.skeleton import GaitPlan, Move, Waypoint
from pipeline.robot.ik import solve_ik
from pipeline.robot.model import Robot
from pipeline.robot.poses import driving_pose, symmetric_footprint
from pipeline.robot.rotations import pose_from_rpy

CALIBRATION_KIND = "calibration"


def _waypoint(robot: Robot, pose: np.ndarray, contacts: np.ndarray, q_ref: np.ndarray
              ) -> Waypoint:
    q = solve_ik(robot, pose, contacts[None], q_ref)[0]
    lift = np.maximum(contacts[:, 2], 0.0)
    return Waypoint(base_pose=pose.copy(), q_rad=q, contacts_world_m=contacts.copy(),
                    lift_m=lift)


def calibration_poses(height_step_m: float = 0.15, shift_m: float = 0.15,
                      tilt_deg: float = 3.0, height_m: float = 2.0
                      ) -> list[tuple[str, np.ndarray]]:
    """(name, base pose (7,)) of every held body pose of parts 1-2, in order."""
    rpy0 = np.zeros(3)
    tilt = np.deg2rad(tilt_deg)
    specs = [
        ("low", [0, 0, height_m - height_step_m], rpy0),
        ("high", [0, 0, height_m + height_step_m], rpy0),
        ("symmetric", [0, 0, height_m], rpy0),
        ("shift +x", [shift_m, 0, height_m], rpy0),
        ("symmetric", [0, 0, height_m], rpy0),
        ("shift -x", [-shift_m, 0, height_m], rpy0),
        ("symmetric", [0, 0, height_m], rpy0),
        ("shift +y", [0, shift_m, height_m], rpy0),
        ("symmetric", [0, 0, height_m], rpy0),
        ("shift -y", [0, -shift_m, height_m], rpy0),
        ("symmetric", [0, 0, height_m], rpy0),
        ("roll", [0, 0, height_m], [tilt, 0, 0]),
        ("symmetric", [0, 0, height_m], rpy0),
        ("pitch", [0, 0, height_m], [0, tilt, 0]),
        ("symmetric", [0, 0, height_m], rpy0),
    ]
    return [(name, pose_from_rpy(np.array(xyz, float), np.array(rpy, float))[0])
            for name, xyz, rpy in specs]


def calibration_plan(robot: Robot, *, lift_m: float = 0.10, height_step_m: float = 0.15,
                     shift_m: float = 0.15, tilt_deg: float = 3.0,
                     legs: tuple[int, ...] | None = None, height_m: float = 2.0,
                     foot_radius_m: float = 1.60, asymmetric: bool = True,
                     poses: list[np.ndarray] | None = None) -> GaitPlan:
    """The calibration routine as a plan (see module docstring).

    ``legs``: the feet lifted in part 3, in order (None: every foot; ``()``: none).
    ``height_m``: standing height of the hip plane; ``foot_radius_m``: footprint circle.
    ``asymmetric=False`` keeps only the symmetric poses of part 1. ``poses``: body poses
    (7,) to hold instead of parts 1-2 (all feet planted on the footprint).
    """
    base0, q0 = driving_pose(robot, height_m, foot_radius_m)
    feet = symmetric_footprint(robot, foot_radius_m)
    current = _waypoint(robot, base0, feet, q0)
    moves: list[Move] = []

    def add(kind: str, leg: int | None, goal: Waypoint, step: int) -> None:
        nonlocal current
        moves.append(Move(index=len(moves), step=step, kind=kind,  # type: ignore[arg-type]
                          leg=leg, start=current, goal=goal))
        current = goal

    if poses is None:
        named = calibration_poses(height_step_m, shift_m, tilt_deg, height_m)
        held = [pose for _, pose in (named if asymmetric else named[:3])]  # low, high, back
    else:
        held = [np.asarray(p, dtype=float) for p in poses]
    for pose in held:
        add("shift", None, _waypoint(robot, pose, feet, current.q_rad), step=0)
    lifted_legs = tuple(range(1, robot.n_legs + 1)) if legs is None else tuple(legs)
    for leg in lifted_legs:
        lifted = feet.copy()
        lifted[leg - 1, 2] = lift_m
        add("lift", leg, _waypoint(robot, base0, lifted, current.q_rad), step=leg)
        add("plant", leg, _waypoint(robot, base0, feet, current.q_rad), step=leg)
    return GaitPlan(kind=CALIBRATION_KIND, robot_name=robot.name, payload_kg=robot.payload_kg,
                    sequence=lifted_legs, step_length_m=0.0,
                    lift_height_m=lift_m, moves=tuple(moves))
