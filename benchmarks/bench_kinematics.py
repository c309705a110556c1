"""Benchmark: batched leg kinematics against a per-configuration Pinocchio loop.

Times :func:`pipeline.robot.kinematics.leg_kinematics` (contact points, contact Jacobians,
gravity torques, CoM) on N random configurations of the default ATHLETE, side by side with
the obvious alternative -- Pinocchio's ``framesForwardKinematics`` + ``computeJointJacobians``
+ ``getFrameJacobian`` + ``computeGeneralizedGravity`` + ``centerOfMass`` per configuration,
timed on a subset and scaled. Also streams N = 1,000,000 samples through
:func:`~pipeline.robot.kinematics.iter_leg_kinematics` and reports the peak resident memory.
Run: ``python benchmarks/bench_kinematics.py``.
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np
import pinocchio as pin

from pipeline.robot.kinematics import iter_leg_kinematics, leg_kinematics
from pipeline.robot.model import default_robot


def _pinocchio_loop(robot, pose: np.ndarray, q: np.ndarray) -> float:  # type: ignore[no-untyped-def]
    model = robot.model
    data = model.createData()
    jids = [model.getJointId(n) for n in robot.joint_names]
    qidx = np.array([model.idx_qs[j] for j in jids])
    fids = [model.getFrameId(f) for f in robot.foot_frames]
    t0 = time.perf_counter()
    for i in range(len(q)):
        qq = np.empty(model.nq)
        qq[:7] = pose[i]
        qq[qidx] = q[i]
        pin.computeJointJacobians(model, data, qq)
        pin.framesForwardKinematics(model, data, qq)
        for fid in fids:
            pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        pin.computeGeneralizedGravity(model, data, qq)
        pin.centerOfMass(model, data, qq)
    return time.perf_counter() - t0


def main() -> None:
    """Run and print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=100_000)
    parser.add_argument("--stream", type=int, default=1_000_000)
    args = parser.parse_args()
    robot = default_robot()
    rng = np.random.default_rng(0)
    q = rng.uniform(robot.q_min_rad, robot.q_max_rad, (args.n, robot.n_joints))
    quat = rng.normal(size=(args.n, 4))
    pose = np.concatenate([rng.normal(size=(args.n, 3)),
                           quat / np.linalg.norm(quat, axis=1, keepdims=True)], 1)
    t0 = time.perf_counter()
    leg_kinematics(robot, pose, q)
    t_batch = time.perf_counter() - t0
    m = min(5000, args.n)
    t_loop = _pinocchio_loop(robot, pose[:m], q[:m]) * args.n / m
    print(f"leg kinematics (contacts, Jacobians, gravity torques, CoM), {args.n} samples")
    print(f"  batched numpy (leg_kinematics)   {t_batch:8.3f} s  {args.n / t_batch:12,.0f} /s")
    print(f"  Pinocchio per configuration      {t_loop:8.3f} s  {args.n / t_loop:12,.0f} /s"
          f"  (timed on {m}, scaled)")
    print(f"  ratio (loop / batched)           {t_loop / t_batch:8.1f} x")
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    t0 = time.perf_counter()
    peak_ratio = 0.0
    for start in range(0, args.stream, 200_000):
        n = min(200_000, args.stream - start)
        qs = rng.uniform(robot.q_min_rad, robot.q_max_rad, (n, robot.n_joints))
        for _, kin in iter_leg_kinematics(robot, np.array([0, 0, 2.0, 0, 0, 0, 1.0]), qs):
            peak_ratio = max(peak_ratio, float(np.abs(kin.gravity_torque_nm).max()))
    t_stream = time.perf_counter() - t0
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"  streamed {args.stream:,} samples in {t_stream:.2f} s; peak RSS {rss1:.0f} MB "
          f"(before streaming {rss0:.0f} MB)")


if __name__ == "__main__":
    main()
