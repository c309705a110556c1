"""Benchmark of ``swaylab predict`` on the default scenario (thesis: 5 m out face 1, 34 steps).

Prints, side by side:
* the wall time of the whole default scenario (all six approaches, ``--workers`` processes;
  target < 20 s on 2 cores) and each approach's peak next to the thesis' Fig. 6.18;
* per-step SQP times of each sway approach and per-pose LP times (persistent HiGHS model vs
  ``scipy.optimize.linprog`` building the LP anew);
* SLSQP with analytic gradients vs SLSQP's finite differences on the same steps (target:
  analytic >= 2x faster), with the optima they reach.

Run: ``python benchmarks/bench_predict.py [--workers 2] [--steps 34]``. Not a test.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pipeline.gait.evaluate import evaluate_plan
from pipeline.gait.lp import build_lp, solve_lp
from pipeline.gait.predict import THESIS_PEAKS, Scenario, predict
from pipeline.gait.sway import optimise_step, step_problems
from pipeline.gait.swaylp import lp_at, optimise_step_lp
from pipeline.robot.model import default_robot


def _stats(xs: list[float] | tuple[float, ...]) -> str:
    a = 1e3 * np.asarray(xs, float)
    if a.size == 0:
        return "-"
    return f"mean {a.mean():7.1f} ms  median {np.median(a):7.1f} ms  max {a.max():7.1f} ms"


def main() -> None:
    """Run the benchmark and print the tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--steps", type=int, default=34, help="steps for the gradient comparison")
    args = ap.parse_args()
    robot = default_robot()
    sc = Scenario(workers=args.workers)
    t0 = time.perf_counter()
    pred = predict(robot, sc)
    wall = time.perf_counter() - t0
    print(f"default scenario, all six approaches, {args.workers} workers: {wall:.1f} s wall "
          f"(target < 20 s); optimisation {pred.timings['optimise_s']:.1f} s")
    print(f"{'approach':20s} {'peak %':>7s} {'thesis %':>8s} {'CPU s':>7s}  per-step SQP")
    for name, a in pred.approaches.items():
        print(f"{name:20s} {100 * a.peak:7.1f} {100 * THESIS_PEAKS[name]:8.0f} {a.wall_s:7.2f}  "
              f"{_stats(a.step_times_s)}")
    heavy = robot.with_payload(sc.payload_kg)
    ref = pred.reference
    for model in ("lp_tangential", "lp_full"):
        cost = evaluate_plan(heavy, ref, model, with_tolerances=False)
        print(f"per-pose LP ({model}, persistent HiGHS model): {_stats(cost.lp_times_s)}")
    # the same LPs built anew each time with scipy.optimize.linprog
    prob = step_problems(heavy, ref, 4, sc.dofs, "lift", sc.min_ssm_m)[0]
    times = []
    for k in range(40):
        e = prob.evaluate(np.array([0.002 * k, -0.001 * k, 0.0]))
        m = build_lp(e.tau_grav, e.jac, prob.tau_max, e.frames.contact[:6][prob.loaded], e.com,
                     heavy.weight_n, 1.0, "full")
        t = time.perf_counter()
        solve_lp(m, e.tau_grav, e.jac, prob.tau_max)
        times.append(time.perf_counter() - t)
    print(f"per-pose LP (full, linprog each time):             {_stats(times)}")
    print(f"\nSQP with analytic vs finite-difference gradients, steps 1..{args.steps} "
          "(one process):")
    rows = []
    for label, solver in (("sway (ZI, epigraph)", "zi"), ("sway + full LP", "lp")):
        ta, tf, diffs, nfa, nff = 0.0, 0.0, [], 0, 0
        steps = range(1, args.steps + 1) if solver == "zi" else range(1, min(args.steps, 8) + 1)
        for s in steps:
            p = step_problems(heavy, ref, s, sc.dofs, "lift", sc.min_ssm_m)[0]
            t = time.perf_counter()
            a = (optimise_step(p, s, "lift") if solver == "zi"
                 else optimise_step_lp(p, s, "lift", variant="full"))
            ta += time.perf_counter() - t
            t = time.perf_counter()
            f = (optimise_step(p, s, "lift", gradient="fd") if solver == "zi"
                 else optimise_step_lp(p, s, "lift", variant="full", gradient="fd"))
            tf += time.perf_counter() - t
            diffs.append(a.cost_opt - f.cost_opt)
            nfa += a.nfev
            nff += f.nfev
        n = len(steps)
        rows.append((label, n, ta, tf, nfa, nff, diffs))
    print(f"{'problem':22s} {'steps':>5s} {'analytic s':>10s} {'FD s':>8s} {'speed-up':>8s} "
          f"{'evals a/FD':>12s} {'max |cost a - cost FD|':>22s} {'mean (a - FD)':>13s}")
    for label, n, ta, tf, nfa, nff, diffs in rows:
        d = np.asarray(diffs)
        print(f"{label:22s} {n:5d} {ta:10.2f} {tf:8.2f} {tf / ta:8.1f} {nfa:5d}/{nff:<6d} "
              f"{np.abs(d).max():22.2e} {d.mean():13.2e}")
    _ = lp_at  # the LP-sway objective used above


if __name__ == "__main__":
    main()
