"""Benchmark: batched leg kinematics against a per-configuration Pinocchio loop.

Times :func:`pipeline.robot.kinematics.leg_kinematics` (contact points, contact Jacobians,
gravity torques, CoM) on N random configurations of the default ATHLETE, side by side with
the obvious alternative -- Pinocchio's ``framesForwardKinematics`` + ``computeJointJacobians``
+ ``getFrameJacobian`` + ``computeGeneralizedGravity`` + ``centerOfMass`` per configuration,
timed on a subset and scaled. Also streams N = 1,000,000 samples through
:func:`~pipeline.robot.kinematics.iter_leg_kinematics` in a fresh process of its own and
reports that process's peak resident memory next to the peak of an identical process that only
imports and builds the robot (so the 100k batch above cannot hide the streaming peak).
Run: ``python benchmarks/bench_kinematics.py [--quick]``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import numpy as np
import pinocchio as pin

from pipeline.robot.kinematics import leg_kinematics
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
    parser.add_argument("--quick", action="store_true", help="n = 10000, stream 200000")
    args = parser.parse_args()
    if args.quick:
        args.n, args.stream = 10_000, 200_000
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
    base_mb = _child_peak_mb(0)
    stream_mb, t_stream = _child_peak_mb(args.stream), _LAST_WALL[0]
    print(f"  streamed {args.stream:,} samples in {t_stream:.2f} s in its own process: peak RSS "
          f"{stream_mb:.0f} MB (the same process without streaming: {base_mb:.0f} MB; "
          f"streaming adds {stream_mb - base_mb:.0f} MB)")


_LAST_WALL = [0.0]


def _child_peak_mb(n_stream: int) -> float:
    """Peak RSS (MB, /proc's VmHWM: ``ru_maxrss`` would carry this process's peak over the
    exec) of a fresh Python process that builds the robot and streams ``n_stream`` random
    configurations (200,000 generated at a time) through iter_leg_kinematics."""
    code = f"""
import resource, time
import numpy as np
from pipeline.robot.kinematics import iter_leg_kinematics
from pipeline.robot.model import default_robot
robot = default_robot()
rng = np.random.default_rng(0)
t0 = time.perf_counter()
peak = 0.0
for start in range(0, {n_stream}, 200_000):
    n = min(200_000, {n_stream} - start)
    qs = rng.uniform(robot.q_min_rad, robot.q_max_rad, (n, robot.n_joints))
    for _, kin in iter_leg_kinematics(robot, np.array([0, 0, 2.0, 0, 0, 0, 1.0]), qs):
        peak = max(peak, float(np.abs(kin.gravity_torque_nm).max()))
# VmHWM: this process's own high-water mark (ru_maxrss keeps the parent's across exec on Linux)
try:
    hwm = next(int(line.split()[1]) for line in open("/proc/self/status")
               if line.startswith("VmHWM:")) / 1024
except OSError:
    hwm = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(hwm, time.perf_counter() - t0)
"""
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True).stdout.split()
    _LAST_WALL[0] = float(out[1])
    return float(out[0])


if __name__ == "__main__":
    main()
