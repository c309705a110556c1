"""Benchmark of ``swaylab predict`` on the default scenario (thesis: 5 m out face 1, 34 steps).

Prints, side by side:
* the wall time of the whole default scenario (all six approaches, ``--workers`` processes;
  target < 20 s on 2 cores) and each approach's peak next to the thesis' Fig. 6.18;
* per-step SQP times of each sway approach and per-pose LP times on the same poses (every move
  of the reference plan, both LP variants), build included: the persistent HiGHS model
  (:class:`~pipeline.gait.lp.LPWorkspace`, only changed coefficients passed) vs
  ``scipy.optimize.linprog`` on a model built anew, with the largest disagreement of the optima;
* SLSQP with analytic gradients vs SLSQP's finite differences on the same steps (target:
  analytic >= 2x faster), with the optima they reach.

Run: ``python benchmarks/bench_predict.py [--workers 2] [--steps 34] [--quick]``. Not a test.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pipeline.gait.evaluate import plan_geometry
from pipeline.gait.lp import LPWorkspace, force_lp
from pipeline.gait.predict import THESIS_PEAKS, Scenario, predict
from pipeline.gait.sway import optimise_step, step_problems
from pipeline.gait.swaylp import optimise_step_lp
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
    ap.add_argument("--quick", action="store_true",
                    help="a 1.5 m walk (12 steps) and the gradient comparison on 4 steps")
    args = ap.parse_args()
    robot = default_robot()
    sc = Scenario(workers=args.workers, distance_m=1.5 if args.quick else 5.0).for_robot(robot)
    if args.quick:
        args.steps = min(args.steps, 4)
    t0 = time.perf_counter()
    pred = predict(robot, sc)
    wall = time.perf_counter() - t0
    print(f"{'default' if sc.is_thesis_scenario else 'quick'} scenario "
          f"({sc.distance_m:g} m, payload {sc.payload:g} kg), all six approaches, "
          f"{args.workers} workers: {wall:.1f} s wall (target < 20 s); optimisation "
          f"{pred.timings['optimise_s']:.1f} s")
    print(f"{'approach':20s} {'peak %':>7s} {'thesis %':>8s} {'CPU s':>7s}  per-step SQP")
    for name, a in pred.approaches.items():
        thesis = f"{100 * THESIS_PEAKS[name]:8.0f}" if sc.is_thesis_scenario else f"{'-':>8s}"
        print(f"{name:20s} {100 * a.peak:7.1f} {thesis} {a.wall_s:7.2f}  "
              f"{_stats(a.step_times_s)}")
    heavy = robot.with_payload(sc.payload)
    ref = pred.reference
    st = plan_geometry(heavy, ref, None)
    planned = [m.goal.lift_m <= 0 for m in ref.moves]
    tau_max = heavy.tau_max_nm.reshape(heavy.n_legs, -1)
    print(f"per-pose LP on the same {len(ref.moves)} poses (the reference plan's moves), "
          "build + solve:")
    for variant in ("tangential", "full"):
        times: dict[str, list[float]] = {"workspace": [], "linprog": []}
        optima: dict[str, list[float]] = {"workspace": [], "linprog": []}
        ws = LPWorkspace()
        for way in ("workspace", "linprog"):
            for i, ld in enumerate(planned):
                lp_args = (st.gravity_torque_nm[i][ld], st.jacobian[i][ld], tau_max[ld],
                           st.contact_world_m[i][ld], st.com_world_m[i], heavy.weight_n,
                           sc.mu_s, variant, st.forces_world_n[i][ld, 2]
                           if variant == "tangential" else None)
                t = time.perf_counter()
                sol = force_lp(*lp_args, workspace=ws if way == "workspace" else None)
                times[way].append(time.perf_counter() - t)
                optima[way].append(sol.t)
        gap = np.nanmax(np.abs(np.subtract(optima["workspace"], optima["linprog"])))
        tw, tl = np.sum(times["workspace"]), np.sum(times["linprog"])
        print(f"  {variant:10s} persistent HiGHS: {_stats(times['workspace'])}")
        print(f"  {variant:10s} linprog anew:     {_stats(times['linprog'])}   "
              f"ratio {tl / tw:.1f} x, max |t_ws - t_linprog| {gap:.1e}")
    print(f"\nSQP with analytic vs finite-difference gradients, steps 1..{args.steps} "
          "(one process):")
    rows = []
    for label, solver in (("sway (ZI, epigraph)", "zi"), ("sway + full LP", "lp")):
        ta, tf, diffs, nfa, nff = 0.0, 0.0, [], 0, 0
        steps = range(1, args.steps + 1) if solver == "zi" else range(1, min(args.steps, 8) + 1)
        for s in steps:
            p = step_problems(heavy, ref, s, sc.dofs, "lift", sc.ssm_m)[0]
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


if __name__ == "__main__":
    main()
