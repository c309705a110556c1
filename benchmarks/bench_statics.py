"""Benchmark: the batched spring-mass solve against per-sample Levenberg-Marquardt, at equal
accuracy.

Builds 100,000 samples of a walking sequence of the default ATHLETE (body swaying around the
driving pose, feet planted, one foot at a time lifting through its load transition in
reverse-wave order) and solves them with :func:`pipeline.statics.compliant.solve_compliant` in
one batched call (Newton, stopping at a balance residual of 1e-9 of the weight). The obvious
alternative, ``scipy.optimize.least_squares(method="lm")`` per sample, is timed on a subset
(scaled to the full count) twice: with SciPy's finite-difference Jacobian and with the exact
Jacobian (:func:`pipeline.statics.compliant_lm.spring_jacobian`), each at the loosest
tolerance (of 1e-6 .. 1e-15) whose worst residual on the subset is at most the batched
solver's worst residual: equal accuracy, not LM at machine precision against Newton at 1e-9.
Prints the times, the ratios, the residuals reached and the force disagreement.
Run: ``python benchmarks/bench_statics.py [--quick]``.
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
from pipeline.statics.compliant_lm import solve_compliant_lm, spring_residual
from pipeline.statics.springs import KGF_N, Springs

REVERSE_WAVE = (6, 5, 4, 1, 2, 3)
LM_TOLERANCES = (1e-6, 1e-8, 1e-10, 1e-12, 1e-15)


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


def lm_residual(contact: np.ndarray, com: np.ndarray, lift: np.ndarray, weight: float,
                springs: Springs, sag: np.ndarray) -> np.ndarray:
    """(M,) max |balance residual| (N; N m) of LM solutions ``sag`` (M, 6)."""
    return np.array([np.abs(spring_residual(sag[i], contact[i] - com[i], lift[i], springs,
                                            weight)).max() for i in range(len(sag))])


def main() -> None:
    """Run the benchmark and print the side-by-side numbers."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=100_000, help="samples (default 100000)")
    parser.add_argument("--loop-subset", type=int, default=400,
                        help="samples timed in each per-sample LM loop (default 400)")
    parser.add_argument("--quick", action="store_true", help="n = 10000, subset 100")
    args = parser.parse_args()
    if args.quick:
        args.n, args.loop_subset = 10_000, 100
    contact, com, lift, weight, springs = walking_sequence(args.n)
    solve_compliant(contact[:1000], com[:1000], weight, springs, lift[:1000])  # warm up
    t0 = time.perf_counter()
    res = solve_compliant(contact, com, weight, springs, lift)
    t_batch = time.perf_counter() - t0
    m = min(args.loop_subset, args.n)
    idx = np.linspace(0, args.n - 1, m).astype(int)
    target = float(np.abs(res.residual[idx]).max())
    sub = (contact[idx], com[idx], lift[idx])
    print(f"spring-mass statics, {args.n} samples of a walking sequence (ATHLETE, 6 feet); "
          f"LM timed on {m} samples and scaled")
    print(f"  batched Newton (solve_compliant)   {t_batch:9.3f} s  {args.n / t_batch:11,.0f} "
          f"/s  worst residual {np.abs(res.residual).max():.1e} (subset {target:.1e}) N, "
          f"mean iterations {res.iterations.mean():.2f}")
    for jac in ("2-point", "analytic"):
        chosen = None
        for tol in LM_TOLERANCES:
            f_lm, sag = solve_compliant_lm(*sub[:2], weight, springs, sub[2], tol=tol,
                                           jacobian=jac)
            worst = float(lm_residual(*sub[:2], sub[2], weight, springs, sag).max())
            if worst <= max(target, 1e-12 * weight) or tol == LM_TOLERANCES[-1]:
                chosen = (tol, worst, f_lm)
                break
        assert chosen is not None
        tol, worst, f_lm = chosen
        t0 = time.perf_counter()
        solve_compliant_lm(*sub[:2], weight, springs, sub[2], tol=tol, jacobian=jac)
        t_loop = (time.perf_counter() - t0) * args.n / m
        dev = float(np.abs(res.forces_world_n[idx] - f_lm).max())
        label = "finite-difference" if jac == "2-point" else "analytic"
        print(f"  per-sample LM, {label:17s} J  {t_loop:9.3f} s  {args.n / t_loop:11,.0f} /s  "
              f"tol {tol:.0e}: worst residual {worst:.1e} N;  batched is "
              f"{t_loop / t_batch:6.1f} x faster;  max |F_batched - F_lm| {dev:.1e} N")
    print(f"  all converged: {bool(res.converged.all())}")


if __name__ == "__main__":
    main()
