"""Benchmark: one step problem's evaluation and its rates per call, this tree beside another.

:meth:`pipeline.gait.stepproblem.StepProblem.evaluate` (torque ratios, joint limits, reach,
SSM at one body offset) and its exact derivatives (``StepEval.rates``) are what the sway and
sway + LP SQPs call about 55 and 20 times per step. Times both per call, in CPU seconds
(``time.process_time``; the least over 10 batches of the offsets and ``--repeat`` alternating
runs: the machine is shared), on the lift problem of
step 3 of a 1.5 m reference walk of ATHLETE (closed-form IK) and of the shipped quadruped
(numerical IK), at ``--calls`` random offsets (+-2 cm, +-0.02 rad), in this tree and in
revision ``--previous`` (default ``main``: the batched kernels' path), each in a child process
of its own (a temporary ``git worktree``, ``previous.py``). Prints the times, their ratio and
the largest relative difference of the torque ratios and their derivatives between the two
trees (the same maths: rounding only).
Run: ``python benchmarks/bench_stepproblem.py [--previous REV] [--calls N] [--repeat R]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from previous import ROOT, previous_tree, tree_env

ROBOTS = ("athlete", "quadruped")
BATCHES = 10
"""The offsets are timed in this many batches; the least time per call of a batch is kept."""


def _child(out: Path, calls: int) -> None:
    """Time this process's tree and write the times (JSON) and values (npz) beside ``out``."""
    from pipeline.gait import plan_reference_gait
    from pipeline.gait.stepproblem import DOF_NAMES, StepEval, StepRates
    from pipeline.gait.sway import step_problems
    from pipeline.robot.model import default_robot, load_robot_file
    from pipeline.robot.quadruped import quadruped_robot_file

    times: dict[str, float] = {}
    values: dict[str, np.ndarray] = {}
    for name in ROBOTS:
        robot = default_robot() if name == "athlete" else load_robot_file(quadruped_robot_file())
        problem = step_problems(robot, plan_reference_gait(robot, distance_m=1.5), 3, DOF_NAMES,
                                "lift", 0.05)[0]
        rng = np.random.default_rng(0)
        thetas = rng.uniform(-0.02, 0.02, (calls, 6))
        problem.evaluate(thetas[0]).rates_fn()  # warm the per-robot caches
        evals: list[StepEval] = []
        rates: list[StepRates] = []
        t_eval, t_rates = np.inf, np.inf
        for batch in np.array_split(thetas, BATCHES):  # the least batch: robust to load spikes
            t0 = time.process_time()
            got = [problem.evaluate(t) for t in batch]
            t1 = time.process_time()
            rates += [e.rates_fn() for e in got]
            t2 = time.process_time()
            evals += got
            t_eval = min(t_eval, (t1 - t0) / len(batch))
            t_rates = min(t_rates, (t2 - t1) / len(batch))
        times[f"{name}_evaluate_us"] = t_eval * 1e6
        times[f"{name}_rates_us"] = t_rates * 1e6
        values[f"{name}_ratio"] = np.array([e.ratio for e in evals])
        values[f"{name}_d_ratio"] = np.array([r.d_ratio for r in rates])
    out.write_text(json.dumps(times))
    np.savez(out.with_suffix(".npz"), **values)


def _run(tree: Path, out: Path, calls: int) -> dict[str, float]:
    subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", str(out),
                    "--calls", str(calls)], check=True, env=tree_env(tree), cwd=tree)
    return dict(json.loads(out.read_text()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--previous", default="main", help="revision to compare with (main)")
    ap.add_argument("--calls", type=int, default=300, help="offsets per robot (300)")
    ap.add_argument("--repeat", type=int, default=3, help="alternating runs per tree (3)")
    ap.add_argument("--child", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        _child(args.child, args.calls)
        return
    with previous_tree(args.previous) as prev, tempfile.TemporaryDirectory() as tmp:
        best: dict[str, dict[str, float]] = {"this": {}, "previous": {}}
        for r in range(args.repeat):
            for label, tree in (("this", ROOT), ("previous", prev)):
                got = _run(tree, Path(tmp) / f"{label}{r}.json", args.calls)
                for k, v in got.items():
                    best[label][k] = min(best[label].get(k, np.inf), v)
        this = np.load(Path(tmp) / "this0.npz")
        other = np.load(Path(tmp) / "previous0.npz")
        print(f"per call, CPU us (least of {args.repeat}); previous = {args.previous}")
        print(f"{'':24s}{'previous':>10s}{'this':>10s}{'speed-up':>10s}")
        for k in best["this"]:
            old, new = best["previous"][k], best["this"][k]
            print(f"{k:24s}{old:10.0f}{new:10.0f}{old / new:9.2f}x")
        for k in this.files:
            diff = np.abs(this[k] - other[k]).max() / np.abs(other[k]).max()
            print(f"largest relative difference of {k}: {diff:.1e}")


if __name__ == "__main__":
    main()
