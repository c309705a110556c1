"""Benchmark: time to telemetry arrays from a 10-minute, 100 Hz zstd MCAP (not a test).

In: nothing (the log is synthesised once with :func:`pipeline.logio.write_log` and cached in
the temp dir). Out: a table on stdout — seconds, ratio to ``swaylab ingest()`` and peak RSS —
for three ways of turning the log into arrays:

1. ``pipeline.ingest.ingest`` (fast path, full alignment: sort, repair, IMU slerp);
2. the plain rosbags loop: ``AnyReader`` + ``deserialize`` per message, arrays in robot order;
3. the mcap loop: ``mcap.reader`` + ``mcap_ros2`` ``iter_decoded_messages``, same arrays.

The baselines build only the per-message arrays (no alignment), so the comparison favours
them. Each method runs in its own subprocess, so each peak RSS is that method's alone.

Run: ``python benchmarks/bench_ingest.py [--minutes 10] [--repeat 1]``.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

TOPICS = ("/joint_states", "/imu/data")


CACHE = Path(tempfile.gettempdir()) / "swaylab-bench"


def make_log(minutes: float, compression: str = "zstd") -> Path:
    """The cached benchmark log (36-joint JointState + IMU at 100 Hz, MCAP, ``compression``)."""
    from pipeline.logio import write_log
    from pipeline.logio.synthetic import synthetic_streams

    CACHE.mkdir(exist_ok=True)
    suffix = "" if compression == "zstd" else f"_{compression}"
    path = CACHE / f"bench_{minutes:g}min_100hz{suffix}.mcap"
    if not path.exists():
        t0 = time.perf_counter()
        streams = synthetic_streams(duration_s=60.0 * minutes, rate_hz=100.0,
                                    imu_rate_hz=100.0, ranges=False)
        write_log(streams, path, "mcap", compression=compression)
        print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB) in "
              f"{time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return path


def _arrays(names: list[str], rows: list[tuple[int, list[str], object, object, object]],
            imu: list[tuple[int, list[float]]]) -> dict[str, np.ndarray]:
    """Per-message rows -> (N, J) arrays in robot joint order, as ingest returns them."""
    from pipeline.robot.names import default_joint_names

    joints = default_joint_names()
    col = {n: j for j, n in enumerate(joints)}
    n = len(rows)
    out = {k: np.full((n, len(joints)), np.nan) for k in ("q", "qd", "effort")}
    stamps = np.zeros(n, np.int64)
    for i, (stamp, msg_names, pos, vel, eff) in enumerate(rows):
        idx = [col[m] for m in msg_names]
        stamps[i] = stamp
        out["q"][i, idx] = pos
        out["qd"][i, idx] = vel
        out["effort"][i, idx] = eff
    out["stamp_ns"] = stamps
    out["imu"] = np.array([v for _, v in imu])
    del names
    return out


def run_ingest(path: Path) -> int:
    from pipeline.ingest import ingest

    return len(ingest(path))


def run_rosbags(path: Path) -> int:
    from rosbags.highlevel import AnyReader

    rows: list[tuple[int, list[str], object, object, object]] = []
    imu: list[tuple[int, list[float]]] = []
    with AnyReader([path]) as reader:
        conns = [c for c in reader.connections if c.topic in TOPICS]
        for conn, _log, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            st = msg.header.stamp  # type: ignore[attr-defined]
            stamp = st.sec * 1_000_000_000 + st.nanosec
            if conn.topic == "/joint_states":
                rows.append((stamp, list(msg.name), msg.position, msg.velocity,  # type: ignore
                             msg.effort))  # type: ignore[attr-defined]
            else:
                o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration  # type: ignore
                imu.append((stamp, [o.x, o.y, o.z, o.w, w.x, w.y, w.z, a.x, a.y, a.z]))
    return len(_arrays([], rows, imu)["q"])


def run_mcap(path: Path) -> int:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    rows: list[tuple[int, list[str], object, object, object]] = []
    imu: list[tuple[int, list[float]]] = []
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _s, channel, _m, msg in reader.iter_decoded_messages(topics=list(TOPICS),
                                                                 log_time_order=False):
            st = msg.header.stamp
            stamp = st.sec * 1_000_000_000 + st.nanosec
            if channel.topic == "/joint_states":
                rows.append((stamp, list(msg.name), msg.position, msg.velocity, msg.effort))
            else:
                o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
                imu.append((stamp, [o.x, o.y, o.z, o.w, w.x, w.y, w.z, a.x, a.y, a.z]))
    return len(_arrays([], rows, imu)["q"])


METHODS = {"swaylab ingest()": run_ingest, "rosbags AnyReader loop": run_rosbags,
           "mcap + mcap_ros2 loop": run_mcap}


def _child(method: str, path: Path) -> None:
    t0 = time.perf_counter()
    n = METHODS[method](path)
    seconds = time.perf_counter() - t0
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: KiB
    print(json.dumps({"seconds": seconds, "rss_mb": rss_mb, "samples": n}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--repeat", type=int, default=1, help="runs per method (best kept)")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--log", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _child(args.child, args.log)
        return
    path = make_log(args.minutes)
    print(f"log: {path} ({path.stat().st_size / 1e6:.1f} MB, {args.minutes:g} min at 100 Hz, "
          "36-joint JointState + Imu, zstd MCAP)")
    results: dict[str, dict[str, float]] = {}
    for method in METHODS:
        best: dict[str, float] | None = None
        for _ in range(args.repeat):
            done = subprocess.run([sys.executable, __file__, "--child", method, "--log",
                                   str(path)], capture_output=True, text=True, check=True)
            res = json.loads(done.stdout.strip().splitlines()[-1])
            if best is None or res["seconds"] < best["seconds"]:
                best = res
        assert best is not None
        results[method] = best
    base = results["swaylab ingest()"]["seconds"]
    print(f"{'method':<26} {'seconds':>9} {'x ingest':>9} {'peak RSS MB':>12} {'samples':>8}")
    for method, res in results.items():
        print(f"{method:<26} {res['seconds']:>9.2f} {res['seconds'] / base:>9.2f} "
              f"{res['rss_mb']:>12.0f} {int(res['samples']):>8}")
    ratio = results["rosbags AnyReader loop"]["seconds"] / base
    print(f"ingest is {ratio:.1f}x faster than the rosbags loop (target >= 3x): "
          f"{'met' if ratio >= 3 else 'NOT met'}")


if __name__ == "__main__":
    main()
