"""Benchmark: peak memory of ``swaylab run``, ``batch`` (one worker) and ``export`` on a long
log, this tree side by side with a previous revision (not a test).

In: nothing (the long walk of ``bench_run.py``: its 34-step reference walk continued by
repeating one steady gait cycle, 100 Hz joint states and IMU, MCAP, cached in the temporary
directory). Out: a table on stdout: per command and tree, wall seconds and the peak resident
memory of the command's processes.

How: a fresh, small helper process runs the command and reports
``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss``: the peak RSS (the kernel's VmHWM) of the
largest process among its waited-for descendants: the CLI process, and for ``batch`` the
Dask scheduler side and the worker process that estimated the log (a worker's nanny waits for
it). Forking the command straight from this process would count this process's pages in the
child's peak before its exec.

The previous revision (``--previous REV``: the commit before the windowed estimate reached
every command; none by default) is checked out as a temporary ``git worktree``
(``previous.py``, shared with ``bench_run.py``) and run there with ``PYTHONPATH`` pointing at it.
It estimated the whole log at once in ``run``, ``batch`` and ``export``: measure it on a
shorter log (``--previous-minutes``, default 10) on a shared machine; it needs a few GB an hour.

Targets (issue 18): the 1-hour log through ``run`` and through ``batch`` in <= 1 GB peak RSS;
``export`` streamed to disk in bounded memory (independent of the log's length).

Measured (1-hour walk, 78 MB MCAP, load average 11 on 2 cores), before -> after: run
1173 -> 570 MB (1139 -> 709 s), batch 1286 -> 598 MB (266 -> 132 s), export 2347 -> 497 MB
(333 -> 160 s); on a 3-minute walk export peaks at 418 MB.

Run: ``python benchmarks/bench_memory.py [--minutes 60] [--previous REV]
[--previous-minutes 10] [--commands run,batch,export]``.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from previous import previous_tree, tree_env  # noqa: E402

MEASURE = ("import resource, subprocess, sys, time; t = time.perf_counter(); "
           "p = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, "
           "stderr=subprocess.PIPE, text=True); "
           "print(time.perf_counter() - t, "
           "resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0, p.returncode); "
           "sys.stderr.write(p.stderr[-400:] if p.returncode else '')")
"""The helper: runs argv, prints wall s, the children's peak RSS (MB) and the exit code."""

TARGET_MB = 1024.0


def command(name: str, log: Path, out: Path) -> list[str]:
    """The command line of ``name`` on ``log`` writing under ``out``."""
    if name == "run":
        return ["run", "--reference", str(log), "-o", str(out / "run"), "--approaches",
                "reference", "--capacity", "none"]
    if name == "batch":
        return ["batch", str(log), "-o", str(out / "batch"), "--workers", "1"]
    if name == "export":
        return ["export", str(log), "-o", str(out / "export.mcap")]
    raise SystemExit(f"unknown command {name!r}: give run, batch or export")


def measure(tree: Path, name: str, log: Path) -> tuple[float, float, int, str]:
    """(wall s, peak RSS MB, exit code, stderr tail) of ``swaylab NAME`` run from ``tree``."""
    out = Path(tempfile.mkdtemp(prefix="bench-mem-"))
    env = tree_env(tree)
    try:
        done = subprocess.run([sys.executable, "-c", MEASURE, sys.executable, "-m",
                               "pipeline.cli.main", *command(name, log, out)],
                              capture_output=True, text=True, cwd=tree, env=env, check=True)
    finally:
        shutil.rmtree(out, ignore_errors=True)
    wall, rss, code = done.stdout.split()
    return float(wall), float(rss), int(code), done.stderr.strip()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=60.0, help="long log, min (default 60)")
    ap.add_argument("--previous", default="", metavar="REV",
                    help="a git revision to compare with (default: none)")
    ap.add_argument("--previous-minutes", type=float, default=10.0,
                    help="log length for the previous revision, min (default 10)")
    ap.add_argument("--commands", default="run,batch,export")
    args = ap.parse_args()
    names = [c for c in args.commands.split(",") if c]
    with contextlib.ExitStack() as stack:
        prev = stack.enter_context(previous_tree(args.previous)) if args.previous else None
        run_cases(args, names, prev)


def run_cases(args: argparse.Namespace, names: list[str], prev: Path | None) -> None:
    """Measure every command on each (tree, log length) case and print the table."""
    from bench_run import make_long_walk

    cases: list[tuple[str, Path, float]] = []
    if prev is not None:
        cases.append((f"previous ({args.previous})", prev, args.previous_minutes))
        cases.append(("this tree", ROOT, args.previous_minutes))
    if prev is None or args.minutes != args.previous_minutes:
        cases.append(("this tree", ROOT, args.minutes))
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    print(f"{'command':8s} {'tree':22s} {'log':>8s} {'wall s':>8s} {'peak RSS MB':>12s}  note")
    for label, tree, minutes in cases:
        t0 = time.perf_counter()
        log = make_long_walk(minutes)
        made = time.perf_counter() - t0
        if made > 1.0:
            print(f"  (made {log.name}, {log.stat().st_size / 1e6:.0f} MB, in {made:.0f} s)")
        for name in names:
            wall, rss, code, err = measure(tree, name, log)
            note = "" if code == 0 else f"exit {code}: {err.splitlines()[-1] if err else ''}"
            if not note and name in ("run", "batch") and minutes >= 60:
                met = "met" if rss <= TARGET_MB else "NOT met"
                note = f"target <= {TARGET_MB:.0f} MB: {met}"
            print(f"{name:8s} {label:22s} {minutes:6g} m {wall:8.1f} {rss:12.0f}  {note}",
                  flush=True)


if __name__ == "__main__":
    main()
