"""Benchmark: ``swaylab export`` of a 10-minute walk, batched CDR vs rosbags per message (not a
test).

In: the cached 10-minute simulated walk (100 Hz) of ``bench_estimate.py``. Out: a table on
stdout: seconds to serialise the estimate topics (about 14 messages per joint-state sample) with
:func:`pipeline.export.topics.estimate_topics` (one rosbags template per topic, then numpy)
and with one rosbags ``serialize_cdr`` call per message (the obvious way), their ratio, and the
time of the rest of the export (reading the raw log, writing the MCAP).

Run: ``python benchmarks/bench_export.py [--minutes 10] [--quick]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def per_message(est: Any, stamps: np.ndarray) -> int:
    """The same topics serialised one rosbags call per message; returns the message count."""
    from pipeline.logio.serialize import typestore_for

    ts = typestore_for("cdr")
    t = ts.types
    vec, empty = t["geometry_msgs/msg/Vector3"], np.zeros(0)
    lay = t["std_msgs/msg/MultiArrayLayout"]
    dim = t["std_msgs/msg/MultiArrayDimension"]
    names = list(est.joint_names)
    count = 0
    for i in range(len(est)):
        sec, nsec = divmod(int(stamps[i]), 1_000_000_000)
        header = t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id="world")
        p = est.base_pose[i].tolist()
        msgs = [t["geometry_msgs/msg/PoseStamped"](header=header, pose=t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]),
            orientation=t["geometry_msgs/msg/Quaternion"](x=p[3], y=p[4], z=p[5], w=p[6])))]
        for leg in range(est.forces.shape[1]):
            f = est.forces[i, leg].tolist()
            msgs.append(t["geometry_msgs/msg/WrenchStamped"](
                header=header, wrench=t["geometry_msgs/msg/Wrench"](
                    force=vec(x=f[0], y=f[1], z=f[2]), torque=vec(x=0.0, y=0.0, z=0.0))))
        for arr in (est.tau_ratio, est.tau_ratio_measured, est.tau, est.tau_measured):
            msgs.append(t["sensor_msgs/msg/JointState"](
                header=header, name=names, position=empty, velocity=empty,
                effort=np.ascontiguousarray(arr[i], dtype=float)))
        msgs.append(t["std_msgs/msg/Float64MultiArray"](
            layout=lay(dim=[dim(label="estimated,measured", size=2, stride=2)], data_offset=0),
            data=np.array([est.max_tau_ratio[i], est.max_tau_ratio_measured[i]], float)))
        msgs.append(t["std_msgs/msg/UInt8MultiArray"](
            layout=lay(dim=[dim(label="leg", size=6, stride=6)], data_offset=0),
            data=est.in_contact[i].astype(np.uint8)))
        for m in msgs:
            ts.serialize_cdr(m, m.__msgtype__)
        count += len(msgs)
    return count


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--minutes", type=float, default=10.0, help="log length (default 10)")
    parser.add_argument("--quick", action="store_true", help="a 1-minute log")
    args = parser.parse_args()
    from bench_estimate import make_walk_log

    from pipeline.estimate import estimate
    from pipeline.export.api import sample_times
    from pipeline.export.raw import read_raw
    from pipeline.export.topics import estimate_topics
    from pipeline.export.write import write_mcap
    from pipeline.ingest import ingest
    from pipeline.robot.model import default_robot

    log = make_walk_log(1.0 if args.quick else args.minutes)
    tel = ingest(log)
    est = estimate(tel, default_robot())
    t0 = time.perf_counter()
    raw = read_raw(log)
    t_raw = time.perf_counter() - t0
    log_ns = sample_times(tel, raw)
    estimate_topics(est, tel.stamp_ns, log_ns)  # warm rosbags' generated codecs for both ways
    t0 = time.perf_counter()
    topics = estimate_topics(est, tel.stamp_ns, log_ns)
    t_batched = time.perf_counter() - t0
    n_batched = sum(len(x.payloads) for x in topics)
    t0 = time.perf_counter()
    n_loop = per_message(est, tel.stamp_ns)
    t_loop = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        write_mcap(Path(d) / "out.mcap", [*raw.topics, *topics])
        t_write = time.perf_counter() - t0
        size = (Path(d) / "out.mcap").stat().st_size
    print(f"{log.name}: {len(est)} samples; {n_batched} estimate messages "
          f"({n_loop} in the per-message loop, moves excluded)")
    print(f"  {'serialise estimate topics':<36} {'s':>7} {'ratio':>7}")
    print(f"  {'batched (rosbags template + numpy)':<36} {t_batched:7.2f} {1.0:7.2f}")
    print(f"  {'rosbags serialize_cdr per message':<36} {t_loop:7.2f} {t_loop / t_batched:7.1f}")
    print(f"  read the raw log {t_raw:.2f} s; write the MCAP ({size / 1e6:.1f} MB, "
          f"{n_batched + sum(len(x.payloads) for x in raw.topics)} messages) {t_write:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
