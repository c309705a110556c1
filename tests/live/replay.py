"""A recorder stand-in: replay a log's messages into a new MCAP file in real time.

Run as a process: ``python tests/live/replay.py SRC DST --times TIMES.jsonl [--flush-s 0.2]
[--speed 1] [--no-finish] [--start-delay-s 0]``. Reads every message of the MCAP ``SRC``
(``mcap`` reader, log-time order), writes them to ``DST`` with the ``mcap`` Writer (schemas
and channels as in ``SRC``), each at its log time relative to the first (divided by
``--speed``), and finishes the chunk in progress every ``--flush-s`` seconds of log time, as
a recorder does (``Writer.flush``: the chunk, its message indexes, then the file's buffer).
``TIMES.jsonl`` gets one line per joint-state message: ``{"stamp_ns", "added_unix_s",
"flushed_unix_s"}`` (its header stamp, the wall time it was handed to the writer and the
wall time its chunk reached the file). ``--no-finish`` leaves the file without its footer
(a recorder killed); otherwise ``Writer.finish`` closes it and ``DONE`` is printed.
``--wait-for PATH``: the file is created with its header at once, the messages start once
``PATH`` exists (the test starts the watcher in between).
"""

from __future__ import annotations

import argparse
import json
import struct
import sys
import time
from pathlib import Path


def header_stamp_ns(payload: bytes) -> int:
    """The header stamp of a CDR or ROS 1 message starting with a std_msgs/Header: seconds
    and nanoseconds at bytes 4..12 in both (after the CDR encapsulation / the ROS 1 seq)."""
    sec, nsec = struct.unpack_from("<iI", payload, 4)
    return sec * 1_000_000_000 + nsec


def main(argv: list[str] | None = None) -> int:
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    ap = argparse.ArgumentParser()
    ap.add_argument("src", type=Path)
    ap.add_argument("dst", type=Path)
    ap.add_argument("--times", type=Path, required=True)
    ap.add_argument("--flush-s", type=float, default=0.2)
    ap.add_argument("--speed", type=float, default=1.0)
    ap.add_argument("--no-finish", action="store_true")
    ap.add_argument("--start-delay-s", type=float, default=0.0)
    ap.add_argument("--joint-topic", default="/joint_states")
    ap.add_argument("--wait-for", type=Path)
    a = ap.parse_args(argv)
    with a.src.open("rb") as fi:
        reader = make_reader(fi)
        header = reader.get_header()
        items = list(reader.iter_messages(log_time_order=True))
    time.sleep(a.start_delay_s)
    fo = a.dst.open("wb")
    writer = Writer(fo, chunk_size=1 << 30, compression=CompressionType.ZSTD)
    writer.start(profile=header.profile, library="swaylab test replay")
    fo.flush()
    while a.wait_for is not None and not a.wait_for.exists():
        time.sleep(0.02)
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    pending: list[int] = []
    times = a.times.open("w", encoding="utf-8")
    added: dict[int, float] = {}
    t_first = items[0][2].log_time
    wall0 = time.time()
    last_flush = t_first

    def flush() -> None:
        writer.flush()
        now = time.time()
        for stamp in pending:
            times.write(json.dumps({"stamp_ns": stamp, "added_unix_s": added.pop(stamp),
                                    "flushed_unix_s": now}) + "\n")
        times.flush()
        pending.clear()

    for schema, channel, msg in items:
        if msg.log_time - last_flush >= a.flush_s * 1e9:
            flush()
            last_flush = msg.log_time
        due = wall0 + (msg.log_time - t_first) * 1e-9 / a.speed
        wait = due - time.time()
        if wait > 0:
            time.sleep(wait)
        if schema is not None and schema.id not in schema_ids:
            schema_ids[schema.id] = writer.register_schema(schema.name, schema.encoding,
                                                           schema.data)
        if channel.id not in channel_ids:
            channel_ids[channel.id] = writer.register_channel(
                channel.topic, channel.message_encoding,
                schema_ids.get(channel.schema_id, 0), dict(channel.metadata))
        writer.add_message(channel_ids[channel.id], log_time=msg.log_time, data=msg.data,
                           publish_time=msg.publish_time, sequence=msg.sequence)
        if channel.topic == a.joint_topic:
            stamp = header_stamp_ns(msg.data)
            added[stamp] = time.time()
            pending.append(stamp)
    flush()
    if not a.no_finish:
        writer.finish()
        print("DONE", flush=True)
    fo.close()
    times.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
