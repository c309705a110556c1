"""Benchmark: the batched spring-mass solve against a per-sample Levenberg-Marquardt loop.

Builds 100,000 samples of a walking sequence of the default ATHLETE (body swaying around the
driving pose, feet planted, one foot at a time lifting through its load transition in
reverse-wave order), solves them with :func:`pipeline.statics.compliant.solve_compliant`
in one batched call, and with ``scipy.optimize.least_squares(method="lm")`` per sample on a
subset (scaled to the full count). Prints both timings, the ratio, and the largest force
disagreement between the two on the subset. Run: ``python benchmarks/bench_statics.py``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pipeline.robot.ik import solve_ik
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import default_robot
from pipeline.robot.poses import driving_pose, symmetric_footprint
from pipeline.robot.rotations import pose_from_rpy
from pipeline.statics.compliant import solve_compliant
from pipeline.statics.compliant_lm import solve_compliant_lm
from pipeline.statics.springs import KGF_N, Springs

REVERSE_WAVE = (6, 5, 4, 1, 2, 3)


def walking_sequence(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, Springs]:
    """Contact points (n, 6, 3), CoM (n, 3), lift heights (n, 6), weight N and springs."""
    robot = default_robot()
    _, q0 = driving_pose(robot)
    t = np.linspace(0.0, 1.0, n)
    phase = (t * 6 * 8) % 6  # eight gait cycles
    leg_idx = np.array(REVERSE_WAVE)[phase.astype(int)] - 1
    frac = phase % 1.0
    lift = np.zeros((n, 6))
    lift[np.arange(n), leg_idx] = 0.08 * np.sin(np.pi * frac)  # up to 8 cm and back down
    sway = 0.08 * np.stack([np.sin(2 * np.pi * 8 * t), np.cos(2 * np.pi * 8 * t)], 1)
    pose = pose_from_rpy(np.column_stack([sway, np.full(n, 2.0)]),
                         np.column_stack([np.zeros((n, 2)), 0.03 * np.sin(2 * np.pi * 3 * t)]))
    feet = np.broadcast_to(symmetric_footprint(robot), (n, 6, 3)).copy()
    feet[..., 2] += lift
    q = solve_ik(robot, pose, feet, q0)
    kin = leg_kinematics(robot, pose, q, jacobians=False, gravity=False)
    k = np.array([3.2, 3.9, 4.6, 4.1, 3.5, 4.8]) * KGF_N * 1e3
    return kin.contact_world_m, kin.com_world_m, lift, robot.weight_n, Springs.create(6, k, k, k)


def main() -> None:
    """Run the benchmark and print the side-by-side numbers."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=100_000, help="samples (default 100000)")
    parser.add_argument("--loop-subset", type=int, default=1000,
                        help="samples timed in the per-sample LM loop (default 1000)")
    args = parser.parse_args()
    contact, com, lift, weight, springs = walking_sequence(args.n)
    solve_compliant(contact[:1000], com[:1000], weight, springs, lift[:1000])  # warm up
    t0 = time.perf_counter()
    res = solve_compliant(contact, com, weight, springs, lift)
    t_batch = time.perf_counter() - t0
    m = min(args.loop_subset, args.n)
    idx = np.linspace(0, args.n - 1, m).astype(int)
    t0 = time.perf_counter()
    f_lm, _ = solve_compliant_lm(contact[idx], com[idx], weight, springs, lift[idx])
    t_loop_subset = time.perf_counter() - t0
    t_loop = t_loop_subset * args.n / m
    dev = np.abs(res.forces_world_n[idx] - f_lm).max()
    print(f"spring-mass statics, {args.n} samples of a walking sequence (ATHLETE, 6 feet)")
    print(f"  batched Newton (solve_compliant)     {t_batch:9.3f} s   "
          f"{args.n / t_batch:12,.0f} samples/s   mean iterations {res.iterations.mean():.2f}")
    print(f"  per-sample least_squares(method=lm)  {t_loop:9.3f} s   "
          f"{args.n / t_loop:12,.0f} samples/s   (timed on {m}, scaled)")
    print(f"  speed-up                             {t_loop / t_batch:9.1f} x")
    print(f"  all converged: {bool(res.converged.all())};  max |F_batched - F_lm| on the "
          f"subset: {dev:.2e} N ({dev / weight:.1e} of the weight)")


if __name__ == "__main__":
    main()
