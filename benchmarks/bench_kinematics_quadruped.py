"""Benchmark: batched leg kinematics on quadrupeds against a per-sample Pinocchio loop.

Times :func:`pipeline.robot.kinematics.leg_kinematics` (foot contact points, contact
Jacobians, gravity torques, CoM) on N = 20,000 random configurations within the joint limits
of the shipped quadruped (3-joint legs, every axis a principal one) and of ANYmal C from the
``example-robot-data`` package when it is installed (its hind and right legs' joints have
unaligned axes, the kernel's general path), side by side with the obvious alternative:
Pinocchio per sample, ``forwardKinematics`` + ``computeJointJacobians`` + the foot frames'
``getFrameJacobian`` + ``computeGeneralizedGravity`` (timed on every sample, not scaled).
Prints samples per second and the ratio (loop time / batched time; > 1: batched faster).
Run: ``python benchmarks/bench_kinematics_quadruped.py [-n N] [--repeat R]``.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot, load_robot
from pipeline.robot.quadruped import quadruped_robot_file

ANYMAL_C_TOML = (Path(__file__).resolve().parents[1] / "tests" / "robot" / "robots"
                 / "anymal_c.toml")
ANYMAL_C_URDF = ("cmeel.prefix/share/example-robot-data/robots/anymal_c_simple_description/"
                 "urdf/anymal.urdf")


def _robots() -> list[tuple[str, Robot]]:
    path = quadruped_robot_file()
    robots = [("swaylab quadruped", load_robot(path.parent / "quadruped.urdf", path))]
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        print("example-robot-data is not installed: ANYmal C left out")
        return robots
    urdf = Path(str(dist.locate_file(ANYMAL_C_URDF)))
    robots.append(("ANYmal C", load_robot(urdf, ANYMAL_C_TOML)))
    return robots


def _samples(robot: Robot, n: int) -> tuple[np.ndarray, np.ndarray]:
    """n base poses (positions within 1 m, unit quaternions) and joint angles (n, J) rad
    uniform within the limits (limits wider than a turn clipped to +-pi)."""
    rng = np.random.default_rng(0)
    q = rng.uniform(np.maximum(robot.q_min_rad, -np.pi), np.minimum(robot.q_max_rad, np.pi),
                    (n, robot.n_joints))
    quat = rng.normal(size=(n, 4))
    pose = np.concatenate([rng.uniform(-1, 1, (n, 3)),
                           quat / np.linalg.norm(quat, axis=1, keepdims=True)], 1)
    return pose, q


def _pinocchio_loop(robot: Robot, pose: np.ndarray, q: np.ndarray) -> float:
    """Seconds for the per-sample Pinocchio loop over every sample."""
    model = robot.model
    data = model.createData()
    qidx = np.array([model.idx_qs[model.getJointId(n)] for n in robot.joint_names])
    fids = [model.getFrameId(f) for f in robot.foot_frames]
    qq = pin.neutral(model)
    t0 = time.perf_counter()
    for i in range(len(q)):
        qq[:7] = pose[i]
        qq[qidx] = q[i]
        pin.forwardKinematics(model, data, qq)
        pin.computeJointJacobians(model, data, qq)
        for fid in fids:
            pin.updateFramePlacement(model, data, fid)
            pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        pin.computeGeneralizedGravity(model, data, qq)
    return time.perf_counter() - t0


def _best(fn, repeat: int) -> float:  # type: ignore[no-untyped-def]
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    """Run and print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=20_000)
    parser.add_argument("--repeat", type=int, default=3, help="best of R runs of each")
    args = parser.parse_args()
    print(f"leg kinematics (foot points, contact Jacobians, gravity torques), {args.n} samples,"
          f" best of {args.repeat}")
    for name, robot in _robots():
        pose, q = _samples(robot, args.n)
        t_batch = _best(lambda: leg_kinematics(robot, pose, q), args.repeat)  # noqa: B023
        t_loop = min(_pinocchio_loop(robot, pose, q) for _ in range(args.repeat))
        print(f"{name} ({robot.n_legs} legs x {robot.joints_per_leg} joints)")
        print(f"  batched numpy (leg_kinematics)  {t_batch:8.3f} s  {args.n / t_batch:12,.0f} /s")
        print(f"  Pinocchio loop per sample       {t_loop:8.3f} s  {args.n / t_loop:12,.0f} /s")
        print(f"  ratio (loop / batched)          {t_loop / t_batch:8.2f} x")


if __name__ == "__main__":
    main()
