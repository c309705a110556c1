"""A tiny hand-built gait plan for the simulator tests: one step of leg 1 and a body shift from
the driving pose, waypoints by solve_ik (independent of the gait planner)."""

from __future__ import annotations

import numpy as np

from pipeline.gait.skeleton import GaitPlan, Move, Waypoint
from pipeline.robot.ik import solve_ik
from pipeline.robot.model import Robot
from pipeline.robot.poses import driving_pose, symmetric_footprint

LIFT_M = 0.10
SWING_M = 0.15
SHIFT_M = 0.05


def _wp(robot: Robot, pose: np.ndarray, contacts: np.ndarray, q_ref: np.ndarray) -> Waypoint:
    q = solve_ik(robot, pose, contacts[None], q_ref)[0]
    return Waypoint(base_pose=pose, q_rad=q, contacts_world_m=contacts,
                    lift_m=np.maximum(contacts[:, 2], 0.0))


def tiny_plan(robot: Robot, leg: int = 1) -> GaitPlan:
    """lift leg by 0.10 m, swing it 0.15 m along +x, plant it, shift the body 0.05 m along +x."""
    base, q0 = driving_pose(robot)
    feet = symmetric_footprint(robot)
    li = leg - 1
    up = feet.copy()
    up[li, 2] = LIFT_M
    over = up.copy()
    over[li, 0] += SWING_M
    down = over.copy()
    down[li, 2] = 0.0
    moved = base.copy()
    moved[0] += SHIFT_M
    w0 = _wp(robot, base, feet, q0)
    w1 = _wp(robot, base, up, w0.q_rad)
    w2 = _wp(robot, base, over, w1.q_rad)
    w3 = _wp(robot, base, down, w2.q_rad)
    w4 = _wp(robot, moved, down, w3.q_rad)
    moves = tuple(Move(index=i, step=1, kind=k, leg=None if k == "shift" else leg,  # type: ignore[arg-type]
                       start=a, goal=b)
                  for i, (k, a, b) in enumerate(zip(("lift", "swing", "plant", "shift"),
                                                    (w0, w1, w2, w3), (w1, w2, w3, w4),
                                                    strict=True)))
    return GaitPlan(kind="test", robot_name=robot.name, payload_kg=robot.payload_kg,
                    sequence=(leg,), step_length_m=SWING_M, lift_height_m=LIFT_M, moves=moves)
