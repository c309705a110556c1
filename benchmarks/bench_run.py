"""Benchmark of the main job: ``swaylab run`` on a 1-hour walk log, with the share of each stage.

The long walk is the simulator's 34-step reference walk (5 m out of face 1) cut after its
start-up and continued by repeating its steady-state gait cycle (steps 13-18, after which
every joint angle is back where it was) until it lasts the asked time: one continuous walk of
hundreds of steps whose footfalls keep advancing (the estimate and the planner see every
step). It is built once
and cached in the platform's temporary directory. Then ``swaylab run --calibration
sample_logs/calibration.mcap --reference LONG -o DIR`` runs in a child process and the stage
wall times are read back from its ``results.json``; the report writing is the rest.
The same is done for the defaults (the shipped sample logs), the issue's 60 s target.

    python benchmarks/bench_run.py            # a 60-minute walk (target: <= 5 min wall)
    python benchmarks/bench_run.py --quick    # a 10-minute walk

The long walk runs twice: with the default approaches (all six) and with the four that need
no SQP over the LP cost (``--approaches reference,sway,tangential_lp,full_lp``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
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


def run_main_job(args: list[str], out: Path) -> tuple[float, dict[str, float], int]:
    """Wall time of ``swaylab run ARGS -o OUT`` in a child, its stage times and exit code."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pipeline.cli.main", "run", *args, "-o",
                           str(out)], capture_output=True, text=True, cwd=ROOT)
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
    print(f"  ({out.name}: reference walk {len(walk.get('steps') or [])} steps, "
          f"{(walk.get('estimate') or {}).get('n_samples')} samples)")
    return wall, stages, proc.returncode


def _print(title: str, wall: float, stages: dict[str, float], code: int, target_s: float
           ) -> None:
    rest = max(wall - sum(stages.values()), 0.0)
    print(f"\n{title}: {wall:.1f} s wall (target <= {target_s:.0f} s: "
          f"{'met' if wall <= target_s else 'NOT met'}; exit {code})")
    print(f"  {'stage':28s} {'wall s':>8s} {'share':>7s}")
    for name, sec in [*stages.items(), ("start-up and the rest", rest)]:
        print(f"  {name:28s} {sec:8.1f} {100 * sec / wall:6.1f} %")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="a 10-minute walk instead of 60")
    ap.add_argument("--minutes", type=float, default=None, help="walk length, min")
    ap.add_argument("--fast-only", action="store_true",
                    help="skip the long walk with all six approaches (the slow sway + LP ones)")
    a = ap.parse_args()
    minutes = a.minutes if a.minutes is not None else (10.0 if a.quick else 60.0)
    t0 = time.perf_counter()
    log = make_long_walk(minutes)
    print(f"long walk: {log.name}, {log.stat().st_size / 1e6:.1f} MB "
          f"(made or cached in {time.perf_counter() - t0:.1f} s)")
    with tempfile.TemporaryDirectory() as tmp:
        wall, stages, code = run_main_job([], Path(tmp) / "defaults")
        _print("defaults (shipped sample logs)", wall, stages, code, 60.0)
        long_args = ["--calibration", str(SAMPLES / "calibration.mcap"), "--reference",
                     str(log)]
        runs: list[tuple[str, list[str]]] = (
            [] if a.fast_only else [("all six approaches (default)", [])])
        runs.append(("--approaches reference,sway,tangential_lp,full_lp",
                     ["--approaches", "reference,sway,tangential_lp,full_lp"]))
        for label, extra in runs:
            wall, stages, code = run_main_job([*long_args, *extra],
                                              Path(tmp) / f"long{len(extra)}")
            _print(f"{minutes:g}-minute walk + the sample calibration, {label}", wall, stages,
                   code, 300.0 * minutes / 60.0)


if __name__ == "__main__":
    main()
