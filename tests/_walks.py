"""Walks planned by hand, not by swaylab's planner: other body schedules for the prediction tests.

In: a robot and a :class:`WalkSpec` (legs stepped, step length, heading, how and when the body
moves, the standing pose). Out: a :class:`~pipeline.gait.skeleton.GaitPlan` the simulator
executes (:func:`walk_plan`), its waypoints by :func:`pipeline.robot.ik.solve_ik` only (no
gait planner involved), and :func:`simulated_walk`, the estimate of its simulated log with
the truth the simulator kept.

Body schedules: ``"before"`` shifts the body by ``shift_fraction`` of a step before each lift
(all feet down); ``"during"`` moves it by the same amount while the foot swings; the shift is
along the heading turned by ``shift_angle_rad`` (diagonal shifts); ``yaw_step_rad`` turns the
body about its vertical axis by that much before each lift and every stepping foot is put at
its old place turned about the start body centre by the accumulated yaw (a turn in place when
``step_m`` is 0). Standing poses: ``"driving"`` (:func:`~pipeline.robot.poses.driving_pose`)
or ``"pitch45"``: every hip yaw 0, hip and knee pitch 45 deg, the foot link vertical, the
body height that puts the tires on the ground.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.gait.skeleton import GaitPlan, Move, MoveKind, Waypoint
from pipeline.robot.ik import solve_ik
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.robot.poses import driving_pose


@dataclass(frozen=True)
class WalkSpec:
    """One hand-made walk (module docstring). Angles in rad, lengths in m."""

    legs: tuple[int, ...] = (4, 5, 6)
    step_m: float = 0.3
    heading_rad: float = 0.0
    schedule: str = "before"
    shift_fraction: float = 1.0 / 6.0
    shift_angle_rad: float = 0.0
    yaw_step_rad: float = 0.0
    stance: str = "driving"
    lift_m: float = 0.10


def pitch45_pose(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """(base pose (7,), q (J,)): hip and knee pitch 45 deg, foot link vertical, tires on z=0."""
    q_leg = np.radians([0.0, 45.0, 45.0, 0.0, 0.0, 0.0])  # HP + KP + AP = 90: foot vertical
    q = np.tile(q_leg, robot.n_legs)
    base = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    kin = leg_kinematics(robot, base, q[None], jacobians=False, gravity=False)
    base[2] = -float(kin.contact_world_m[0, :, 2].mean())
    return base, q


def _rot_z(yaw: float) -> np.ndarray:
    return Rotation.from_euler("z", yaw).as_matrix()


def walk_plan(robot: Robot, spec: WalkSpec) -> GaitPlan:
    """The plan of ``spec`` (module docstring)."""
    base0, q0 = driving_pose(robot) if spec.stance == "driving" else pitch45_pose(robot)
    feet0 = leg_kinematics(robot, base0, q0[None], jacobians=False,
                           gravity=False).contact_world_m[0]
    feet0[:, 2] = 0.0
    d = np.array([np.cos(spec.heading_rad), np.sin(spec.heading_rad), 0.0])
    sa = spec.heading_rad + spec.shift_angle_rad
    d_body = np.array([np.cos(sa), np.sin(sa), 0.0])
    shift = spec.shift_fraction * spec.step_m * d_body
    waypoints: list[tuple[np.ndarray, np.ndarray]] = [(base0.copy(), feet0.copy())]
    kinds: list[tuple[MoveKind, int | None, int]] = []
    base, feet = base0.copy(), feet0.copy()

    def moved(pose: np.ndarray, dyaw: float) -> np.ndarray:
        out = pose.copy()
        out[:3] += shift
        out[3:] = (Rotation.from_euler("z", dyaw) * Rotation.from_quat(pose[3:])).as_quat()
        return out

    for k, leg in enumerate(spec.legs, start=1):
        li = leg - 1
        centre = np.array([base0[0], base0[1], 0.0])
        target = centre + _rot_z(spec.yaw_step_rad) @ (feet[li] - centre) + spec.step_m * d
        if spec.schedule == "before":
            base = moved(base, spec.yaw_step_rad)
            waypoints.append((base.copy(), feet.copy()))
            kinds.append(("shift", None, k))
        up = feet.copy()
        up[li, 2] = spec.lift_m
        waypoints.append((base.copy(), up))
        kinds.append(("lift", leg, k))
        over = feet.copy()
        over[li] = target + np.array([0.0, 0.0, spec.lift_m])
        if spec.schedule == "during":
            base = moved(base, spec.yaw_step_rad)
        waypoints.append((base.copy(), over))
        kinds.append(("swing", leg, k))
        feet = feet.copy()
        feet[li] = target
        waypoints.append((base.copy(), feet.copy()))
        kinds.append(("plant", leg, k))
    poses = np.array([w[0] for w in waypoints])
    contacts = np.array([w[1] for w in waypoints])
    q = solve_ik(robot, poses, contacts, q0)
    wps = [Waypoint(base_pose=p, q_rad=qi, contacts_world_m=c, lift_m=np.maximum(c[:, 2], 0.0))
           for p, qi, c in zip(poses, q, contacts, strict=True)]
    moves = tuple(Move(index=i, step=step, kind=kind, leg=leg, start=wps[i], goal=wps[i + 1])
                  for i, (kind, leg, step) in enumerate(kinds))
    return GaitPlan(kind="hand", robot_name=robot.name, payload_kg=robot.payload_kg,
                    sequence=tuple(dict.fromkeys(spec.legs)), step_length_m=spec.step_m,
                    lift_height_m=spec.lift_m, moves=moves, heading_rad=spec.heading_rad)


def fast_config(seed: int = 0) -> Any:
    """A simulator configuration with short moves and holds (small, fast test logs)."""
    from pipeline.simulate import SimulationConfig

    return SimulationConfig(seed=seed, lift_s=0.6, swing_s=0.8, plant_s=0.6, shift_s=0.8,
                            hold_s=0.4, initial_hold_s=1.0, final_hold_s=1.0)


def simulated_walk(tmp: Path, name: str, robot: Robot, spec: WalkSpec, springs: Any,
                   seed: int = 0) -> tuple[Path, Any, Any]:
    """Simulate ``spec`` on ``springs``, write ``tmp/name.mcap`` with its truth sidecar and
    return (log path, truth, truth metadata)."""
    from pipeline.simulate import read_truth, simulate, write_simulation

    sim = simulate(robot, walk_plan(robot, spec), springs, fast_config(seed))
    path = tmp / f"{name}.mcap"
    write_simulation(sim, path, "mcap")
    truth, meta = read_truth(path)
    return path, truth, meta
