"""Benchmark of the main job: ``swaylab run`` on a 1-hour walk log, with the share of each stage.

The long walk is the simulator's full 34-step reference walk (5 m out of face 1, about
4.4 min), repeated end to end until it lasts the asked time: the stance at the end of the walk
is the stance at its start, so the repeated log is one continuous walk of hundreds of steps
(the footfalls keep advancing; the estimate and the planner see every step). It is built once
and cached in the platform's temporary directory. Then ``swaylab run --calibration
sample_logs/calibration.mcap --reference LONG -o DIR`` runs in a child process and the stage
wall times are read back from its ``results.json``; the report writing is the rest.
The same is done for the defaults (the shipped sample logs), the issue's 60 s target.

    python benchmarks/bench_run.py            # a 60-minute walk (target: <= 5 min wall)
    python benchmarks/bench_run.py --quick    # a 10-minute walk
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

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "sample_logs"


def _tile(arr: np.ndarray, reps: int) -> np.ndarray:
    return np.concatenate([arr] * reps, axis=0)


def _tile_stamps(stamps: np.ndarray, reps: int, period_ns: int) -> np.ndarray:
    return np.concatenate([stamps + k * period_ns for k in range(reps)])


def make_long_walk(minutes: float) -> Path:
    """The cached long-walk MCAP of about ``minutes`` minutes (module docstring)."""
    from pipeline.logio.write import write_log
    from pipeline.robot.model import default_robot
    from pipeline.simulate.config import SimulationConfig
    from pipeline.simulate.plans import build_plan
    from pipeline.simulate.run import simulate
    from pipeline.simulate.springs_truth import true_springs

    path = Path(tempfile.gettempdir()) / f"swaylab-bench-run-{minutes:g}min.mcap"
    if path.exists():
        return path
    robot = default_robot()
    springs = true_springs(robot.n_legs, np.random.default_rng([1, 0x5EED]))
    plan = build_plan(robot, "reference", n_steps=34)
    sim = simulate(robot, plan, springs, SimulationConfig(seed=1))
    js = sim.streams.joint_states
    dt_ns = int(np.median(np.diff(js.header_stamp_ns)))
    period_ns = int(js.header_stamp_ns[-1] - js.header_stamp_ns[0]) + dt_ns
    reps = max(1, int(np.ceil(minutes * 60e9 / period_ns)))
    js_long = replace(js, header_stamp_ns=_tile_stamps(js.header_stamp_ns, reps, period_ns),
                      log_time_ns=_tile_stamps(js.log_time_ns, reps, period_ns),
                      position=_tile(js.position, reps), velocity=_tile(js.velocity, reps),
                      effort=_tile(js.effort, reps))
    imu = sim.streams.imu
    imu_long = None if imu is None else replace(
        imu, header_stamp_ns=_tile_stamps(imu.header_stamp_ns, reps, period_ns),
        log_time_ns=_tile_stamps(imu.log_time_ns, reps, period_ns),
        orientation_xyzw=_tile(imu.orientation_xyzw, reps),
        angular_velocity=_tile(imu.angular_velocity, reps),
        linear_acceleration=_tile(imu.linear_acceleration, reps))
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
    return wall, stages, proc.returncode


def _print(title: str, wall: float, stages: dict[str, float], code: int, target_s: float
           ) -> None:
    rest = max(wall - sum(stages.values()), 0.0)
    print(f"\n{title}: {wall:.1f} s wall (target <= {target_s:.0f} s: "
          f"{'met' if wall <= target_s else 'NOT met'}; exit {code})")
    print(f"  {'stage':28s} {'wall s':>8s} {'share':>7s}")
    for name, sec in [*stages.items(), ("start-up, report writing", rest)]:
        print(f"  {name:28s} {sec:8.1f} {100 * sec / wall:6.1f} %")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="a 10-minute walk instead of 60")
    ap.add_argument("--minutes", type=float, default=None, help="walk length, min")
    a = ap.parse_args()
    minutes = a.minutes if a.minutes is not None else (10.0 if a.quick else 60.0)
    t0 = time.perf_counter()
    log = make_long_walk(minutes)
    print(f"long walk: {log.name}, {log.stat().st_size / 1e6:.1f} MB "
          f"(made or cached in {time.perf_counter() - t0:.1f} s)")
    with tempfile.TemporaryDirectory() as tmp:
        wall, stages, code = run_main_job([], Path(tmp) / "defaults")
        _print("defaults (shipped sample logs)", wall, stages, code, 60.0)
        wall, stages, code = run_main_job(
            ["--calibration", str(SAMPLES / "calibration.mcap"), "--reference", str(log)],
            Path(tmp) / "long")
        _print(f"{minutes:g}-minute walk + the sample calibration", wall, stages, code,
               300.0 * minutes / 60.0)


if __name__ == "__main__":
    main()
