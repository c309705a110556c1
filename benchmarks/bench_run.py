"""Benchmark of the main job: ``swaylab run`` on a 1-hour walk log, with the share of each stage.

The long walk is the simulator's 34-step reference walk (5 m out of face 1) cut after its
start-up and continued by repeating its steady-state gait cycle (steps 13-18, after which
every joint angle is back where it was) until it lasts the asked time: one continuous walk of
hundreds of steps whose footfalls keep advancing (the estimate and the planner see every
step). It is built once
and cached in the platform's temporary directory. Then ``swaylab run --calibration
sample_logs/calibration.mcap --reference LONG -o DIR`` runs in a child process and the stage
wall times are read back from its ``results.json``; the report writing is the rest.
The same is done for the defaults (the shipped sample logs). Target (issue 21): the 1-hour
walk with all six approaches from log to report in <= 60 s on 2 cores.

    python benchmarks/bench_run.py                     # a 60-minute walk (target: <= 60 s)
    python benchmarks/bench_run.py --quick             # a 10-minute walk
    python benchmarks/bench_run.py --cases long6 --previous REV   # beside revision REV

The long walk runs twice: with the default approaches (all six) and with the four that need
no SQP over the LP cost (``--approaches reference,sway,tangential_lp,full_lp``); ``--cases``
picks among the defaults and those two. ``--previous REV`` checks REV out as a temporary
``git worktree`` (``previous.py``, shared with ``bench_memory.py``), runs the same command
there (``PYTHONPATH`` pointing at it) before this tree's, and prints per case a table
stage | REV | this | ratio (this / REV, the stage times from each ``results.json``, the
total wall from the shell) and the largest difference between the two trees' predicted
peaks (torque-ratio points): per step for the reference and sway gaits (what results.json
keeps per step), the walk's peak for every approach. Timings on a
shared machine are inflated by the load: compare the ratios of one run, and quote the load
average printed with them.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from previous import ROOT, previous_tree, tree_env

SAMPLES = ROOT / "sample_logs"


S = TypeVar("S", bound=Any)

PERIOD_STEPS = (13, 19)
"""Steps 13-18 of the 34-step reference walk are one steady-state gait cycle: every joint
angle at the lift of step 19 equals the one at the lift of step 13 (the stance repeats,
six footfalls further on), so the samples of that cycle can be repeated end to end."""


def _window(stamps: np.ndarray, t0_ns: int, t1_ns: int) -> np.ndarray:
    return np.flatnonzero((stamps >= t0_ns) & (stamps < t1_ns))


def _repeat(stream: S, names: tuple[str, ...], head: np.ndarray, cycle: np.ndarray,
            reps: int, period_ns: int) -> S:
    """``stream`` with samples ``head`` then ``cycle`` repeated ``reps`` times (stamps shifted
    by a period each time)."""
    idx = np.concatenate([head, *([cycle] * reps)])
    shift = np.concatenate([np.zeros(head.size, np.int64),
                            *[np.full(cycle.size, k * period_ns, np.int64) for k in range(reps)]])
    fields = {n: np.asarray(getattr(stream, n))[idx] for n in names}
    for n in ("header_stamp_ns", "log_time_ns"):
        fields[n] = np.asarray(getattr(stream, n))[idx] + shift
    return replace(stream, **fields)


def make_long_walk(minutes: float) -> Path:
    """The cached long-walk MCAP of about ``minutes`` minutes: the 34-step walk's first 12
    steps, then its steady-state cycle (steps 13-18) repeated (see :data:`PERIOD_STEPS`)."""
    from pipeline.logio.write import write_log
    from pipeline.robot.model import default_robot
    from pipeline.simulate.config import SimulationConfig
    from pipeline.simulate.plans import build_plan
    from pipeline.simulate.run import simulate
    from pipeline.simulate.springs_truth import true_springs

    path = Path(tempfile.gettempdir()) / f"swaylab-bench-run-{minutes:g}min.v2.mcap"
    if path.exists():
        return path
    robot = default_robot()
    springs = true_springs(robot.n_legs, np.random.default_rng([1, 0x5EED]))
    plan = build_plan(robot, "reference", n_steps=34)
    sim = simulate(robot, plan, springs, SimulationConfig(seed=1))
    lift_t = {m["step"]: m["t_start"] for m in sim.meta["moves"] if m["kind"] == "lift"}
    t0_ns, t1_ns = (round(lift_t[k] * 1e9) for k in PERIOD_STEPS)
    period_ns = t1_ns - t0_ns
    js = sim.streams.joint_states
    head_s = (int(js.header_stamp_ns[0]), t0_ns)
    reps = max(1, int(np.ceil((minutes * 60e9 - (t0_ns - head_s[0])) / period_ns)))
    js_long = _repeat(js, ("position", "velocity", "effort"),
                      _window(js.header_stamp_ns, *head_s), _window(js.header_stamp_ns, t0_ns,
                                                                    t1_ns), reps, period_ns)
    imu = sim.streams.imu
    imu_long = None if imu is None else _repeat(
        imu, ("orientation_xyzw", "angular_velocity", "linear_acceleration"),
        _window(imu.header_stamp_ns, 0, t0_ns), _window(imu.header_stamp_ns, t0_ns, t1_ns),
        reps, period_ns)
    streams = replace(sim.streams, joint_states=js_long, imu=imu_long, ranges=())
    tmp = path.with_suffix(".part.mcap")
    write_log(streams, tmp, "mcap")
    tmp.replace(path)
    return path


@dataclass
class RunTimes:
    """One ``swaylab run``: wall time from the shell (s), the stage times (s), the exit code
    and per approach the predicted peak of every step of the reference walk (NaN where a
    step is not predicted)."""

    wall_s: float
    stages: dict[str, float]
    code: int
    step_peaks: dict[str, np.ndarray] = field(default_factory=dict)


def run_main_job(args: list[str], out: Path, tree: Path = ROOT) -> RunTimes:
    """``swaylab run ARGS -o OUT`` in a child running ``tree``'s code: its wall time, stage
    times (read back from ``results.json``; the report's from its summary line), exit code
    and the reference walk's per-step predicted peaks."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pipeline.cli.main", "run", *args, "-o",
                           str(out)], capture_output=True, text=True, cwd=tree,
                          env=tree_env(tree))
    wall = time.perf_counter() - t0
    if not (out / "results.json").exists():
        raise SystemExit(f"swaylab run failed: {proc.stderr.strip()[-500:]}")
    doc = json.loads((out / "results.json").read_text())
    stages: dict[str, float] = {}
    for s in doc["run"]["stages"]:
        stages[s["stage"]] = stages.get(s["stage"], 0.0) + float(s["wall_s"])
    for line in proc.stdout.splitlines():  # the report is written after results.json
        if line.startswith("report "):
            stages["report (figures, HTML, PDF)"] = float(line.split(" s ")[0].split()[-1])
    walk = doc.get("reference") or {}
    print(f"  ({tree.name if tree != ROOT else 'this tree'}, {out.name}: reference walk "
          f"{len(walk.get('steps') or [])} steps, "
          f"{(walk.get('estimate') or {}).get('n_samples')} samples)", flush=True)
    return RunTimes(wall, stages, proc.returncode, step_peaks(walk))


def step_peaks(walk: dict[str, Any]) -> dict[str, np.ndarray]:
    """What a walk section of results.json holds of the prediction: the (n_steps,) predicted
    step peaks of the reference and sway gaits, and each approach's walk peak (1,)."""
    rows = walk.get("steps") or []
    out = {f"{g} (per step)": np.array([np.nan if r.get(f"predicted_{g}_peak") is None
                                        else float(r[f"predicted_{g}_peak"]) for r in rows])
           for g in ("reference", "sway")}
    for a in walk.get("approaches") or []:
        out[f"{a['name']} (walk peak)"] = np.array(
            [np.nan if a.get("peak") is None else float(a["peak"])])
    return out


def _print(title: str, run: RunTimes, target_s: float) -> None:
    wall, stages = run.wall_s, run.stages
    rest = max(wall - sum(stages.values()), 0.0)
    print(f"\n{title}: {wall:.1f} s wall (target <= {target_s:.0f} s: "
          f"{'met' if wall <= target_s else 'NOT met'}; exit {run.code})")
    print(f"  {'stage':28s} {'wall s':>8s} {'share':>7s}")
    for name, sec in [*stages.items(), ("start-up and the rest", rest)]:
        print(f"  {name:28s} {sec:8.1f} {100 * sec / wall:6.1f} %")


def print_beside(title: str, rev: str, old: RunTimes, new: RunTimes, target_s: float) -> None:
    """The stage table of ``rev`` and this tree side by side (ratio = this / rev), then per
    approach the largest difference of the predicted peaks (torque-ratio points)."""
    print(f"\n{title} (load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs; "
          f"target <= {target_s:.0f} s: {'met' if new.wall_s <= target_s else 'NOT met'})")
    print(f"  {'stage':28s} {rev[:12]:>12s} {'this':>8s} {'ratio':>7s}")
    names = list(dict.fromkeys([*old.stages, *new.stages]))
    rows = [(n, old.stages.get(n, float("nan")), new.stages.get(n, float("nan")))
            for n in names]
    rows.append(("total wall (shell)", old.wall_s, new.wall_s))
    for name, t_old, t_new in rows:
        print(f"  {name:28s} {t_old:12.1f} {t_new:8.1f} "
              f"{t_new / t_old if t_old else float('nan'):7.2f}")
    print(f"  exit codes {old.code} / {new.code}; predicted peaks, this vs {rev[:12]}:")
    for name in dict.fromkeys([*old.step_peaks, *new.step_peaks]):
        a = old.step_peaks.get(name, np.empty(0))
        b = new.step_peaks.get(name, np.empty(0))
        if a.shape != b.shape:
            print(f"    {name:30s} counts differ: {a.size} vs {b.size}")
            continue
        both = np.isfinite(a) & np.isfinite(b)
        diff = 100 * np.abs(a - b)[both].max() if both.any() else float("nan")
        print(f"    {name:30s} {a.size:4d} value(s), max |difference| {diff:.4f} points, "
              f"{int((np.isfinite(a) != np.isfinite(b)).sum())} predicted in one only")


CASES = ("defaults", "long6", "long4")
"""``--cases``: the shipped sample logs; the long walk with all six approaches; with the four
that need no SQP over the LP cost."""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="a 10-minute walk instead of 60")
    ap.add_argument("--minutes", type=float, default=None, help="walk length, min")
    ap.add_argument("--fast-only", action="store_true",
                    help="skip the long walk with all six approaches (the slow sway + LP ones)")
    ap.add_argument("--cases", default=",".join(CASES),
                    help=f"comma-separated, of {', '.join(CASES)} (default all)")
    ap.add_argument("--previous", default="", metavar="REV",
                    help="a git revision to run beside this tree (a temporary worktree)")
    a = ap.parse_args()
    minutes = a.minutes if a.minutes is not None else (10.0 if a.quick else 60.0)
    cases = [c for c in a.cases.split(",") if c and not (a.fast_only and c == "long6")]
    bad = [c for c in cases if c not in CASES]
    if bad:
        raise SystemExit(f"unknown case(s) {bad}: give some of {', '.join(CASES)}")
    t0 = time.perf_counter()
    log = make_long_walk(minutes)
    print(f"long walk: {log.name}, {log.stat().st_size / 1e6:.1f} MB "
          f"(made or cached in {time.perf_counter() - t0:.1f} s)")
    long_args = ["--calibration", str(SAMPLES / "calibration.mcap"), "--reference", str(log)]
    runs = {"defaults": ("defaults (shipped sample logs)", [], 60.0),
            "long6": (f"{minutes:g}-minute walk + the sample calibration, all six approaches "
                      "(default)", long_args, 60.0 * minutes / 60.0),
            "long4": (f"{minutes:g}-minute walk + the sample calibration, --approaches "
                      "reference,sway,tangential_lp,full_lp",
                      [*long_args, "--approaches", "reference,sway,tangential_lp,full_lp"],
                      60.0 * minutes / 60.0)}
    with tempfile.TemporaryDirectory() as tmp, contextlib.ExitStack() as stack:
        prev = stack.enter_context(previous_tree(a.previous)) if a.previous else None
        for case in cases:
            title, args, target = runs[case]
            old = None if prev is None else run_main_job(args, Path(tmp) / f"prev-{case}", prev)
            new = run_main_job(args, Path(tmp) / case)
            if old is None:
                _print(title, new, target)
            else:
                print_beside(title, a.previous, old, new, target)


if __name__ == "__main__":
    main()
