"""Benchmark: the command line as a user runs it, every command its own process (not a test).

In: nothing (the 10-minute, 100 Hz zstd MCAP of ``bench_ingest.py`` is made once and cached).
Out: two tables on stdout, wall seconds of whole processes run side by side in one run
(interleaved, ``--repeat`` rounds, the median kept):

1. start-up: ``python -c "import numpy"`` against ``swaylab --help`` and ``swaylab COMMAND
   --help`` for every command of this installation; target: each within 3x the numpy import.
2. ingest from the shell: a plain script reading the joint positions with rosbags'
   ``AnyReader`` + ``deserialize`` against ``swaylab ingest LOG -o OUT.npz`` and
   ``-o OUT.parquet``; target: both >= 3x faster than the script.

``--before SRC`` adds the same commands run from an earlier source tree of swaylab
(``PYTHONPATH=SRC python -m pipeline.cli.main``), for before/after figures.

Run: ``python benchmarks/bench_cli.py [--minutes 10] [--repeat 5] [--quick] [--before SRC]``.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_ingest

ROSBAGS_SCRIPT = """
import sys
from pathlib import Path
import numpy as np
from rosbags.highlevel import AnyReader
rows = []
with AnyReader([Path(sys.argv[1])]) as reader:
    conns = [c for c in reader.connections if c.topic == "/joint_states"]
    for conn, _t, raw in reader.messages(connections=conns):
        rows.append(reader.deserialize(raw, conn.msgtype).position)
print(np.array(rows).shape)
"""
"""The baseline: joint positions of every JointState message, read the plain rosbags way."""


def wall(cmd: list[str], env: dict[str, str] | None = None) -> tuple[float, float]:
    """(wall, CPU) seconds of one process, CPU = its user + system time (fails loudly on a
    non-zero exit). On a shared machine CPU time is the steadier figure."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False,
                          cwd=tempfile.gettempdir())  # not a source tree: -m finds the install
    dt = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise RuntimeError(f"{cmd} exited {done.returncode}: {done.stderr[-500:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return dt, cpu


def swaylab_cmd(before: Path | None) -> tuple[list[str], dict[str, str] | None]:
    """The command prefix (and environment) of this installation or of a source tree."""
    if before is None:
        return [sys.executable, "-m", "pipeline.cli.main"], None
    return [sys.executable, "-m", "pipeline.cli.main"], {**os.environ,
                                                         "PYTHONPATH": str(before)}


def commands() -> list[str]:
    from pipeline.cli.main import available_commands

    return available_commands()


def run_side_by_side(cases: dict[str, tuple[list[str], dict[str, str] | None]], repeat: int,
                     cleanup: Path | None = None) -> dict[str, tuple[float, float]]:
    """Median (wall, CPU) seconds per case; the cases run interleaved, round after round."""
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in cases}
    for _ in range(repeat):
        for name, (cmd, env) in cases.items():
            if cleanup is not None:
                for f in cleanup.iterdir():
                    f.unlink()
            times[name].append(wall(cmd, env))
    return {name: (statistics.median(t[0] for t in ts), statistics.median(t[1] for t in ts))
            for name, ts in times.items()}


def startup(repeat: int, before: Path | None) -> None:
    cases: dict[str, tuple[list[str], dict[str, str] | None]] = {
        'python -c "import numpy"': ([sys.executable, "-c", "import numpy"], None)}
    for label, src in (("", None), ("before: ", before)):
        if label and src is None:
            continue
        prefix, env = swaylab_cmd(src)
        cases[f"{label}swaylab --help"] = ([*prefix, "--help"], env)
        for name in commands():
            cases[f"{label}swaylab {name} --help"] = ([*prefix, name, "--help"], env)
    med = run_side_by_side(cases, repeat)
    base, base_cpu = med['python -c "import numpy"']
    print(f"start-up, median of {repeat} (target: within 3x the numpy import)")
    print(f"{'command':<40} {'wall s':>8} {'x numpy':>8} {'CPU s':>7} {'x numpy':>8}  target")
    for name, (sec, cpu) in med.items():
        ratio = sec / base
        verdict = "" if name.startswith(("python", "before")) else (
            "met" if ratio <= 3.0 else "NOT met")
        print(f"{name:<40} {sec:>8.3f} {ratio:>8.2f} {cpu:>7.3f} {cpu / base_cpu:>8.2f}  "
              f"{verdict}")


def ingest_from_shell(minutes: float, repeat: int, before: Path | None) -> None:
    log = bench_ingest.make_log(minutes)
    with tempfile.TemporaryDirectory(dir=bench_ingest.CACHE) as tmp:
        out = Path(tmp)
        cases: dict[str, tuple[list[str], dict[str, str] | None]] = {
            "rosbags AnyReader + deserialize script": (
                [sys.executable, "-c", ROSBAGS_SCRIPT, str(log)], None)}
        for label, src in (("", None), ("before: ", before)):
            if label and src is None:
                continue
            prefix, env = swaylab_cmd(src)
            for ext in (".npz", ".parquet"):
                cases[f"{label}swaylab ingest LOG -o OUT{ext}"] = (
                    [*prefix, "ingest", str(log), "-o", str(out / f"out{ext}")], env)
        med = run_side_by_side(cases, repeat, cleanup=out)
    base, base_cpu = med["rosbags AnyReader + deserialize script"]
    print(f"\ningest from the shell: {log.name} ({log.stat().st_size / 1e6:.0f} MB, "
          f"{minutes:g} min at 100 Hz, 36-joint JointState + Imu, zstd MCAP), median of {repeat}"
          " (target: >= 3x faster than the script)")
    print(f"{'command':<40} {'wall s':>8} {'speed-up':>9} {'CPU s':>7} {'speed-up':>9}  target")
    for name, (sec, cpu) in med.items():
        ratio = base / sec
        verdict = "" if not name.startswith("swaylab") else ("met" if ratio >= 3.0 else
                                                            "NOT met")
        print(f"{name:<40} {sec:>8.2f} {ratio:>8.2f}x {cpu:>7.2f} {base_cpu / cpu:>8.2f}x  "
              f"{verdict}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--repeat", type=int, default=5, help="rounds (the median is kept)")
    parser.add_argument("--quick", action="store_true", help="1-minute log, 2 rounds")
    parser.add_argument("--before", type=Path, default=None, metavar="SRC",
                        help="also run an earlier swaylab source tree (the folder holding its "
                             "pipeline/ package)")
    args = parser.parse_args()
    minutes, repeat = (1.0, 2) if args.quick else (args.minutes, args.repeat)
    startup(repeat, args.before)
    ingest_from_shell(minutes, repeat, args.before)


if __name__ == "__main__":
    main()
