"""Benchmark: the batched numerical leg IK on a quadruped against a per-target Pinocchio loop.

Solves N = 10,000 base poses x 4 legs of ANYmal C (example-robot-data; the shipped swaylab
quadruped when the package is missing) with :func:`pipeline.robot.ik.solve_ik` (damped least
squares batched over samples and legs, :mod:`pipeline.robot.ik_numeric`) and with the obvious
alternative: per target (one base pose, four feet), the same damped least-squares iteration
on Pinocchio's ``framesForwardKinematics`` + ``computeJointJacobians`` + the foot frames'
``getFrameJacobian`` (LOCAL_WORLD_ALIGNED), clamped to the joint limits, until every foot is
within 1e-11 m (at most 60 iterations). Targets: the feet of random joint angles within
+-0.4 rad of the robot file's stand (clipped to the limits) at random base poses (+-5 cm,
+-0.1 rad about the stand); both start from the stand angles. Prints targets per second, the
largest foot error of each (Pinocchio forward kinematics) and the ratio (loop / batched).
Run: ``python benchmarks/bench_ik.py [-n N] [--repeat R]``.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from pipeline.robot.ik import solve_ik
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot, load_robot, load_robot_file
from pipeline.robot.poses import stand_pose
from pipeline.robot.quadruped import quadruped_robot_file
from pipeline.robot.rotations import pose_from_rpy

ANYMAL_C_TOML = (Path(__file__).resolve().parents[1] / "tests" / "robot" / "robots"
                 / "anymal_c.toml")
ANYMAL_C_URDF = ("cmeel.prefix/share/example-robot-data/robots/anymal_c_simple_description/"
                 "urdf/anymal.urdf")
TOL_M = 1e-11
MAX_ITER = 60


def _robot() -> tuple[str, Robot]:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        print("example-robot-data is not installed: the shipped quadruped instead of ANYmal C")
        return "swaylab quadruped", load_robot_file(quadruped_robot_file())
    return "ANYmal C", load_robot(Path(str(dist.locate_file(ANYMAL_C_URDF))), ANYMAL_C_TOML)


def _targets(robot: Robot, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Base poses (n, 7), contact targets (n, L, 3) {W} and the stand angles (J,)."""
    rng = np.random.default_rng(0)
    base, q_stand = stand_pose(robot)
    q = np.clip(q_stand + rng.uniform(-0.4, 0.4, (n, robot.n_joints)), robot.q_min_rad,
                robot.q_max_rad)
    pose = pose_from_rpy(base[:3] + rng.uniform(-0.05, 0.05, (n, 3)),
                         rng.uniform(-0.1, 0.1, (n, 3)))
    contacts = leg_kinematics(robot, pose, q, jacobians=False, gravity=False).contact_world_m
    return pose, contacts, q_stand


def _pinocchio_dls(robot: Robot, pose: np.ndarray, contacts: np.ndarray, q0: np.ndarray
                   ) -> tuple[float, np.ndarray]:
    """Seconds and the solutions (n, J) of the per-target Pinocchio DLS loop."""
    model = robot.model
    data = model.createData()
    n_leg = robot.joints_per_leg
    qidx = np.array([model.idx_qs[model.getJointId(j)] for j in robot.joint_names])
    vidx = np.array([model.idx_vs[model.getJointId(j)] for j in robot.joint_names])
    fids = [model.getFrameId(f) for f in robot.foot_frames]
    feet = contacts + np.array([0.0, 0.0, robot.wheel_radius_m])
    lo, hi = robot.q_min_rad, robot.q_max_rad
    out = np.empty((len(pose), robot.n_joints))
    qq = pin.neutral(model)
    eye = np.eye(3)
    t0 = time.perf_counter()
    for i in range(len(pose)):
        qq[:7] = pose[i]
        q = q0.copy()
        for _ in range(MAX_ITER):
            qq[qidx] = q
            pin.framesForwardKinematics(model, data, qq)
            pin.computeJointJacobians(model, data, qq)
            worst = 0.0
            for leg, fid in enumerate(fids):
                err = feet[i, leg] - data.oMf[fid].translation
                e2 = float(err @ err)
                worst = max(worst, e2)
                cols = vidx[leg * n_leg:(leg + 1) * n_leg]
                jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3, cols]
                step = jac.T @ np.linalg.solve(jac @ jac.T + e2 * eye, err)
                sl = slice(leg * n_leg, (leg + 1) * n_leg)
                q[sl] = np.clip(q[sl] + step, lo[sl], hi[sl])
            if worst <= TOL_M**2:
                break
        out[i] = q
    return time.perf_counter() - t0, out


def _error(robot: Robot, pose: np.ndarray, q: np.ndarray, contacts: np.ndarray) -> float:
    """Largest contact-point error (m) of angles (n, J), by Pinocchio forward kinematics."""
    model = robot.model
    data = model.createData()
    qidx = np.array([model.idx_qs[model.getJointId(j)] for j in robot.joint_names])
    fids = [model.getFrameId(f) for f in robot.foot_frames]
    qq = pin.neutral(model)
    worst = 0.0
    for i in range(len(q)):
        qq[:7] = pose[i]
        qq[qidx] = q[i]
        pin.framesForwardKinematics(model, data, qq)
        for leg, fid in enumerate(fids):
            c = data.oMf[fid].translation - np.array([0.0, 0.0, robot.wheel_radius_m])
            worst = max(worst, float(np.linalg.norm(c - contacts[i, leg])))
    return worst


def main() -> None:
    """Run and print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=10_000)
    parser.add_argument("--repeat", type=int, default=3, help="best of R runs of the batch")
    args = parser.parse_args()
    name, robot = _robot()
    pose, contacts, q_stand = _targets(robot, args.n)
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        q_batch = solve_ik(robot, pose, contacts, q_stand)
        times.append(time.perf_counter() - t0)
    t_batch = min(times)
    t_loop, q_loop = _pinocchio_dls(robot, pose, contacts, q_stand)
    n_t = args.n * robot.n_legs
    print(f"leg IK, {name}: {args.n} base poses x {robot.n_legs} legs x "
          f"{robot.joints_per_leg} joints = {n_t} targets (batch best of {args.repeat})")
    print(f"  batched numpy DLS (solve_ik)   {t_batch:8.3f} s  {n_t / t_batch:12,.0f} /s  "
          f"max foot error {_error(robot, pose, q_batch, contacts):.1e} m")
    print(f"  Pinocchio DLS loop per target  {t_loop:8.3f} s  {n_t / t_loop:12,.0f} /s  "
          f"max foot error {_error(robot, pose, q_loop, contacts):.1e} m")
    print(f"  ratio (loop / batched)         {t_loop / t_batch:8.2f} x")


if __name__ == "__main__":
    main()
