"""Helpers shared by the tests (importable as ``tests._support``)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from pipeline.logio import SensorStreams
from pipeline.robot.model import Robot


def random_configurations(robot: Robot, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """n random base poses (unnormalised quaternions, positions within 3 m) and joint angles
    uniform within the limits."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.q_min_rad, robot.q_max_rad, size=(n, robot.n_joints))
    pose = np.concatenate([rng.uniform(-3, 3, size=(n, 3)), rng.normal(size=(n, 4))], axis=1)
    return pose, q


def pinocchio_q(robot: Robot, pose: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Pinocchio configuration vector (nq,) of one swaylab sample: base pose (7,) with its
    quaternion normalised, joint angles (J,) placed at each joint's ``idx_q``."""
    import pinocchio as pin

    model = robot.model
    qq = pin.neutral(model)
    qq[:3] = pose[:3]
    qq[3:7] = pose[3:] / np.linalg.norm(pose[3:])
    for j, name in enumerate(robot.joint_names):
        qq[model.idx_qs[model.getJointId(name)]] = q[j]
    return qq


def with_joint_states(streams: SensorStreams, **changes: object) -> SensorStreams:
    """``streams`` with fields of its JointStateStream replaced (validated again)."""
    return replace(streams, joint_states=replace(streams.joint_states, **changes))  # type: ignore[arg-type]
