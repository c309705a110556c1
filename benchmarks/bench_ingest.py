"""Benchmark: time to telemetry arrays from a 10-minute, 100 Hz log (not a test).

In: nothing (the log is synthesised once with :func:`pipeline.logio.write_log` and cached in
the temp dir; with ``--writers`` it is also rewritten by the libraries' own writers: mcap's
``Writer`` with other options, rosbags' rosbag2 ``Writer`` with mcap and sqlite3 storage and
rosbags' rosbag1 ``Writer``). Out: a table on stdout per log — seconds inside the method,
seconds of the whole process (interpreter start and imports included: what a user waits
for), CPU seconds of the process, ratio to ``swaylab ingest()`` and peak RSS — for three ways
of turning the log into arrays:

1. ``pipeline.ingest.ingest`` (fast path, full alignment: sort, repair, IMU slerp);
2. the plain rosbags loop: ``AnyReader`` + ``deserialize`` per message, arrays in robot order;
3. the mcap loop: ``mcap.reader`` + ``mcap_ros2`` ``iter_decoded_messages``, same arrays
   (MCAP logs only).

The baselines build only the per-message arrays (no alignment), so the comparison favours
them. Each method runs in its own subprocess, so each peak RSS is that method's alone.
``benchmarks/bench_cli.py`` times the ``swaylab ingest`` command itself.

Run: ``python benchmarks/bench_ingest.py [--minutes 10] [--repeat 1] [--writers] [--quick]``.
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


def rewritten(minutes: float, kind: str) -> Path:
    """The cached benchmark log rewritten by a library's own writer (module docstring)."""
    src = make_log(minutes)
    name = {"mcap-writer": ".lz4.mcap", "rosbag2-mcap": "_rosbag2_mcap",
            "rosbag2-sqlite3": "_rosbag2_sqlite3", "rosbag1": ".bag"}[kind]
    path = src.with_name(src.stem + name)
    if path.exists():
        return path
    from mcap.reader import make_reader

    t0 = time.perf_counter()
    with src.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        records = [(c.topic, summary.schemas[c.schema_id].name, m.log_time, m.data)
                   for _s, c, m in reader.iter_messages(log_time_order=False)]
    if kind == "mcap-writer":
        _write_mcap_writer(src, path)
    else:
        _write_rosbags(records, path, kind)
    print(f"wrote {path} in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return path


def _write_mcap_writer(src: Path, path: Path) -> None:
    """mcap's Writer: lz4 chunks of 4 MiB, no CRCs (the layout without summary Channel
    records, which mcap's own reader refuses, is in the tests)."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    with src.open("rb") as f, path.open("wb") as out:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        w = Writer(out, chunk_size=4 << 20, compression=CompressionType.LZ4,
                   enable_crcs=False)
        w.start(profile="ros2", library="bench")
        sids = {k: w.register_schema(v.name, v.encoding, v.data)
                for k, v in summary.schemas.items()}
        cids = {k: w.register_channel(v.topic, v.message_encoding, sids[v.schema_id])
                for k, v in summary.channels.items()}
        for _s, c, m in reader.iter_messages(log_time_order=False):
            w.add_message(cids[c.id], log_time=m.log_time, data=m.data,
                          publish_time=m.publish_time, sequence=m.sequence)
        w.finish()


def _write_rosbags(records: list[tuple[str, str, int, bytes]], path: Path, kind: str) -> None:
    """rosbags' own writers; ROS 1 payloads converted from CDR by rosbags' typestore."""
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import Writer as Writer2
    from rosbags.rosbag2.enums import StoragePlugin
    from rosbags.typesys import Stores, get_typestore

    types = sorted({(topic, msgtype) for topic, msgtype, _l, _d in records})
    if kind == "rosbag1":
        store1 = get_typestore(Stores.ROS1_NOETIC)
        store2 = get_typestore(Stores.ROS2_HUMBLE)
        with Writer1(path) as w1:
            conns1 = {t: w1.add_connection(t, m, typestore=store1) for t, m in types}
            for topic, msgtype, log, data in records:
                w1.write(conns1[topic], log, store2.cdr_to_ros1(data, msgtype))
        return
    plugin = StoragePlugin.MCAP if kind == "rosbag2-mcap" else StoragePlugin.SQLITE3
    store = get_typestore(Stores.ROS2_HUMBLE)
    with Writer2(path, version=9, storage_plugin=plugin) as w2:
        conns2 = {t: w2.add_connection(t, m, typestore=store) for t, m in types}
        for topic, _msgtype, log, data in records:
            w2.write(conns2[topic], log, data)


WRITERS = ("mcap-writer", "rosbag2-mcap", "rosbag2-sqlite3", "rosbag1")


def _child(method: str, path: Path) -> None:
    t0 = time.perf_counter()
    n = METHODS[method](path)
    seconds = time.perf_counter() - t0
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: KiB
    print(json.dumps({"seconds": seconds, "rss_mb": rss_mb, "samples": n}))


def _measure(method: str, path: Path, repeat: int) -> dict[str, float]:
    """Best of ``repeat`` child runs: in-method seconds, process wall and CPU seconds, RSS."""
    best: dict[str, float] | None = None
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, __file__, "--child", method, "--log",
                               str(path)], capture_output=True, text=True, check=True,
                              cwd=tempfile.gettempdir())
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        res = json.loads(done.stdout.strip().splitlines()[-1])
        res["process_s"] = wall
        res["cpu_s"] = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        if best is None or res["process_s"] < best["process_s"]:
            best = res
    assert best is not None
    return best


def report(path: Path, label: str, repeat: int) -> None:
    """The table for one log."""
    size = sum(f.stat().st_size for f in ([path] if path.is_file() else path.iterdir()))
    print(f"\nlog: {path.name} ({size / 1e6:.1f} MB, {label})")
    methods = [m for m in METHODS if path.suffix == ".mcap" or not m.startswith("mcap")]
    results = {m: _measure(m, path, repeat) for m in methods}
    base = results["swaylab ingest()"]
    print(f"{'method':<26} {'in-method s':>11} {'process s':>10} {'CPU s':>7} "
          f"{'x ingest':>9} {'peak RSS MB':>12} {'samples':>8}")
    for method, res in results.items():
        print(f"{method:<26} {res['seconds']:>11.2f} {res['process_s']:>10.2f} "
              f"{res['cpu_s']:>7.2f} {res['process_s'] / base['process_s']:>9.2f} "
              f"{res['rss_mb']:>12.0f} {int(res['samples']):>8}")
    ratio = results["rosbags AnyReader loop"]["process_s"] / base["process_s"]
    inner = results["rosbags AnyReader loop"]["seconds"] / base["seconds"]
    print(f"process to process, ingest() is {ratio:.1f}x faster than the rosbags loop "
          f"({inner:.1f}x inside the methods); target >= 3x: {'met' if ratio >= 3 else 'NOT met'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--repeat", type=int, default=1, help="runs per method (best kept)")
    parser.add_argument("--writers", action="store_true",
                        help="also on the log rewritten by mcap's and rosbags' own writers")
    parser.add_argument("--quick", action="store_true", help="a 1-minute log")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--make", help=argparse.SUPPRESS)
    parser.add_argument("--log", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _child(args.child, args.log)
        return
    minutes = 1.0 if args.quick else args.minutes
    if args.make:
        rewritten(minutes, args.make)
        return
    if args.writers:  # made in their own processes: a child's peak RSS starts at its parent's
        for kind in WRITERS:
            subprocess.run([sys.executable, __file__, "--make", kind, "--minutes", str(minutes)],
                           check=True)
    what = f"{minutes:g} min at 100 Hz, 36-joint JointState + Imu"
    report(make_log(minutes), f"{what}, zstd MCAP by swaylab's logio", args.repeat)
    if args.writers:
        for kind in WRITERS:
            report(rewritten(minutes, kind), f"{what}, written by {kind}", args.repeat)


if __name__ == "__main__":
    main()
