"""Benchmark: ``swaylab batch`` wall time for 1, 2 and 4 copies of a 10-minute walk (not a test).

In: nothing (a 10-minute simulated reference walk, 100 Hz joint states and IMU, MCAP, made
once by ``bench_estimate.py``'s log maker and cached in the temp dir). Out: tables on stdout:

1. where the time of one log goes, in this process, without Dask: ingest, estimate, the log's
   folder (estimate files, figure, page), and the client-side content hash;
2. the batch on a local Dask cluster (one single-threaded worker process per CPU) for 1, 2 and
   4 copies: cluster start-up, batch wall time, mean per-log worker time, wall time per log
   and the ratio to one copy; then a rerun of the 4 copies (every log reused);
3. what a 100-log campaign would take here and on a cluster of N workers, from those numbers.

The machine may be shared: the numbers are what this run saw.
Run: ``python benchmarks/bench_batch.py [--minutes 10] [--copies 1,2,4] [--quick]``.
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any


def make_walk(minutes: float) -> Path:
    """The cached benchmark walk: ``bench_estimate.py``'s reference-gait log of ``minutes`` at
    100 Hz joint states and IMU (MCAP + truth sidecar), made once."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_estimate import make_walk_log

    return make_walk_log(minutes)


def one_log_breakdown(log: Path, tmp: Path) -> dict[str, float]:
    """Seconds per stage for one log in this process (no Dask)."""
    from pipeline.batch.hashing import content_hash
    from pipeline.batch.settings import BatchSettings
    from pipeline.batch.task import LogJob, process_log, worker_robot
    from pipeline.estimate import estimate
    from pipeline.ingest import ingest

    robot = worker_robot()
    out: dict[str, float] = {}
    t = time.perf_counter()
    digest = content_hash(log)
    out["hash (client)"] = time.perf_counter() - t
    t = time.perf_counter()
    tel = ingest(log)
    out["ingest"] = time.perf_counter() - t
    t = time.perf_counter()
    estimate(tel, robot)
    out["estimate"] = time.perf_counter() - t
    t = time.perf_counter()
    row = process_log(LogJob(str(log), str(tmp / "one"), digest, BatchSettings()))
    total = time.perf_counter() - t
    out["folder: files, figure, page"] = max(total - out["ingest"] - out["estimate"], 0.0)
    out["whole log (process_log)"] = total
    assert row["status"] == "ok", row["error"]
    return out


def warm_worker() -> float:
    """Run on every worker before timing: the imports and the robot model a first task pays."""
    t = time.perf_counter()
    from pipeline.batch.figure import tau_ratio_svg
    from pipeline.batch.task import worker_robot

    worker_robot()
    import numpy as np

    tau_ratio_svg(np.arange(3.0), np.zeros(3), np.zeros(3))
    return time.perf_counter() - t


def timed_work(job: Any) -> dict[str, Any]:
    """process_log, with its whole time on the worker (ingest to folder written) as task_s."""
    from pipeline.batch.task import process_log

    t = time.perf_counter()
    row = process_log(job)
    row["task_s"] = time.perf_counter() - t
    return row


def batch_run(log: Path, copies: int, tmp: Path) -> dict[str, float]:
    """Wall times of one batch over ``copies`` copies of ``log`` on a fresh local cluster."""
    from pipeline.batch import BatchSettings, dask_client, expand_logs
    from pipeline.batch.run import finish_batch, plan_batch, run_jobs

    d = tmp / f"logs{copies}"
    d.mkdir()
    for k in range(copies):
        shutil.copy(log, d / f"walk{k}.mcap")
    logs = expand_logs([str(d / "*.mcap")])
    out = tmp / f"out{copies}"
    t0 = time.perf_counter()
    with dask_client() as client:
        t1 = time.perf_counter()
        warm = max(client.run(warm_worker).values())
        t1w = time.perf_counter()
        plan = plan_batch(logs, out, BatchSettings())
        run_jobs(plan, client, work=timed_work)
        result = finish_batch(plan)
        t2 = time.perf_counter()
        workers = len(client.scheduler_info()["workers"])
    assert result.n_error == 0, [r["error"] for r in result.rows]
    t3 = time.perf_counter()
    plan = plan_batch(logs, out, BatchSettings())  # a rerun: every log is reused
    finish_batch(plan)
    rerun = time.perf_counter() - t3
    per_log = sum(r["task_s"] for r in result.rows) / copies
    return {"workers": workers, "start": t1 - t0, "warm": warm, "warm_wall": t1w - t1,
            "wall": t2 - t1w, "per_log": per_log, "rerun": rerun, "reused": plan.reused}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--minutes", type=float, default=10.0, help="log length (default 10)")
    parser.add_argument("--copies", default="1,2,4", help="batch sizes (default 1,2,4)")
    parser.add_argument("--quick", action="store_true", help="a 1-minute log, copies 1,2")
    args = parser.parse_args()
    minutes = 1.0 if args.quick else args.minutes
    copies = [1, 2] if args.quick else [int(c) for c in args.copies.split(",")]
    log = make_walk(minutes)
    with tempfile.TemporaryDirectory(prefix="swaylab-bench-batch-") as name:
        tmp = Path(name)
        stages = one_log_breakdown(log, tmp)
        print(f"\none {minutes:g}-minute log ({log.stat().st_size / 1e6:.1f} MB), in-process:")
        for stage, sec in stages.items():
            print(f"  {stage:<30} {sec:7.2f} s")
        runs = {n: batch_run(log, n, tmp) for n in copies}
    base = runs[copies[0]]["wall"] / copies[0]
    print(f"\nlocal cluster ({runs[copies[0]]['workers']} worker processes, 1 thread each):")
    print(f"  {'copies':>6} {'start s':>8} {'warm-up s':>9} {'batch wall s':>12} {'s/log':>7} "
          f"{'task s/log':>10} {'wall ratio':>10}")
    for n, r in runs.items():
        print(f"  {n:>6} {r['start']:8.2f} {r['warm_wall']:9.2f} {r['wall']:12.2f} "
              f"{r['wall'] / n:7.2f} {r['per_log']:10.2f} "
              f"{r['wall'] / runs[copies[0]]['wall']:10.2f}")
    print("  (start: local cluster up; warm-up: imports + robot model on every worker, paid "
          "once per worker; batch wall: plan, tasks, tables; task: ingest to folder, on the "
          "worker)")
    last = copies[-1]
    print(f"  rerun of {last} copies (all {runs[last]['reused']} reused, no cluster): "
          f"{runs[last]['rerun']:.2f} s")
    workers = int(runs[last]["workers"])
    warm_s = runs[last]["warm_wall"]
    wall_per_log = runs[last]["wall"] / last  # throughput of this machine, contention included
    alone = runs[copies[0]]["per_log"]  # one task with the machine to itself (as far as it is)
    hash_s = stages["hash (client)"]
    here = 100 * wall_per_log + runs[last]["start"] + warm_s + 100 * hash_s
    print(f"\n100 logs of {minutes:g} min: here ({workers} workers) about {here / 60:.1f} min "
          f"(100 x {wall_per_log:.1f} s wall per log at {last} copies + start-up + warm-up + "
          f"client hashing {100 * hash_s:.1f} s)")
    for n in (8, 32, 100):
        rounds = math.ceil(100 / n)
        t = rounds * alone + 100 * hash_s + warm_s
        print(f"  on {n:>3} dedicated workers: about {t / 60:.1f} min ({rounds} rounds of "
              f"{alone:.1f} s, one task per worker at a time; shared file system assumed)")
    print(f"(wall time per log for one copy: {base:.2f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
