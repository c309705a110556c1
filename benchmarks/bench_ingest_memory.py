"""Benchmark: peak resident memory of ingest on a >= 1 GB log, streaming vs in-memory (not a test).

In: nothing (an uncompressed MCAP of ``--minutes`` of 36-joint JointState + IMU at 100 Hz is
synthesised once with :func:`pipeline.logio.write_log` and cached under
``swaylab-bench/`` in the temporary directory; 85 min is about 1.06 GB).
Out: a table on stdout — log size, seconds and peak RSS (MB) of

1. ``swaylab ingest big.mcap -o out.parquet`` (the bounded-memory streaming export,
   :func:`pipeline.ingest.stream.ingest_to_file`), run as a subprocess of this script;
2. ``pipeline.ingest.ingest(big.mcap)`` (the in-memory :class:`Telemetry`), in a subprocess;
3. ``ingest()`` + ``write_telemetry(tel, "out.parquet")``: what ``swaylab ingest`` did before.

Peak RSS is ``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss`` read after each child exits
(each child runs alone, after a fresh measurement helper, so the figure is that child's peak).
Target: streaming peak RSS < 500 MB.

Run: ``python benchmarks/bench_ingest_memory.py [--minutes 85] [--window-s 30]``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_ingest

CACHE = bench_ingest.CACHE


def make_log(minutes: float) -> Path:
    """The cached uncompressed benchmark log (``bench_ingest.make_log`` without zstd)."""
    return bench_ingest.make_log(minutes, compression="none")


def _run_child(cmd: list[str]) -> tuple[float, float, str]:
    """Run ``cmd`` alone in a subprocess started from a fresh helper process.

    ``RUSAGE_CHILDREN`` is the maximum over all waited-for descendants, so each measurement
    runs in its own helper interpreter that waits for the one command and reports its peak.
    """
    helper = ("import json, resource, subprocess, sys, time\n"
              "t0 = time.perf_counter()\n"
              "done = subprocess.run(sys.argv[1:], capture_output=True, text=True)\n"
              "dt = time.perf_counter() - t0\n"
              "rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024\n"
              "print(json.dumps({'rc': done.returncode, 'seconds': dt, 'rss_mb': rss,\n"
              "                  'out': done.stdout[-2000:], 'err': done.stderr[-2000:]}))\n")
    res = subprocess.run([sys.executable, "-c", helper, *cmd], capture_output=True, text=True,
                         check=True)
    info = json.loads(res.stdout.strip().splitlines()[-1])
    if info["rc"] != 0:
        raise RuntimeError(f"{cmd} failed ({info['rc']}): {info['err']}")
    return float(info["seconds"]), float(info["rss_mb"]), str(info["out"])


IN_MEMORY = ("import sys; from pipeline.ingest import ingest; tel = ingest(sys.argv[1]); "
             "print(len(tel))")
IN_MEMORY_WRITE = ("import sys; from pipeline.ingest import ingest; "
                   "from pipeline.ingest.export import write_telemetry; "
                   "write_telemetry(ingest(sys.argv[1]), sys.argv[2])")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=85.0)
    parser.add_argument("--window-s", type=float, default=30.0)
    parser.add_argument("--skip-in-memory", action="store_true")
    args = parser.parse_args()
    path = make_log(args.minutes)
    size_mb = path.stat().st_size / 1e6
    swaylab = shutil.which("swaylab") or str(Path(sys.executable).with_name("swaylab"))
    rows: list[tuple[str, float, float]] = []
    with tempfile.TemporaryDirectory(dir=CACHE) as tmp:
        out = Path(tmp) / "out.parquet"
        sec, rss, _ = _run_child([swaylab, "ingest", str(path), "-o", str(out),
                                  "--window-s", str(args.window_s)])
        rows.append((f"swaylab ingest -o out.parquet (window {args.window_s:g} s)", sec, rss))
        out_mb = out.stat().st_size / 1e6
        if not args.skip_in_memory:
            sec, rss, _ = _run_child([sys.executable, "-c", IN_MEMORY, str(path)])
            rows.append(("ingest() in memory (Telemetry only)", sec, rss))
            sec, rss, _ = _run_child([sys.executable, "-c", IN_MEMORY_WRITE, str(path),
                                      str(Path(tmp) / "mem.parquet")])
            rows.append(("ingest() + write_telemetry(.parquet) (old CLI)", sec, rss))
    print(f"log: {path} ({size_mb:.0f} MB, {args.minutes:g} min at 100 Hz, 36-joint "
          f"JointState + Imu, uncompressed MCAP); parquet written: {out_mb:.0f} MB")
    print(f"{'method':<48} {'seconds':>8} {'peak RSS MB':>12}")
    for name, sec, rss in rows:
        print(f"{name:<48} {sec:>8.1f} {rss:>12.0f}")
    stream_rss = rows[0][2]
    print(f"streaming peak RSS {stream_rss:.0f} MB (target < 500 MB): "
          f"{'met' if stream_rss < 500 else 'NOT met'}")
    print(json.dumps({"log_mb": size_mb, "results": rows}), file=sys.stderr)


if __name__ == "__main__":
    main()
