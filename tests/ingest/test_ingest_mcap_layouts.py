"""Valid MCAP layouts: a reference log rewritten by mcap's own ``Writer`` under its options
ingests identically; so do logs written by rosbags' own writers.

The reference is written by :func:`pipeline.logio.write_log`; its records are read back with
mcap's reader and written again with ``mcap.writer.Writer`` under every layout option the
writer has (chunking, chunk size, compression, index types, statistics, summary offsets,
CRCs, the optional summary copies of Channel and Schema records, log times locally out of
order). Every variant must give the reference's telemetry, bit for bit, and the same counts.
"""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer

from pipeline.ingest import ingest
from pipeline.ingest.telemetry import Telemetry
from pipeline.logio import SensorStreams, write_log

DEFAULTS: dict[str, Any] = {
    "use_chunking": True, "chunk_size": 1 << 20, "compression": CompressionType.ZSTD,
    "index_types": IndexType.ALL, "use_statistics": True, "use_summary_offsets": True,
    "repeat_channels": True, "repeat_schemas": True, "enable_crcs": True,
    "enable_data_crcs": False, "shuffle": False}

ONE_AT_A_TIME: list[dict[str, Any]] = [
    {"use_chunking": False}, {"chunk_size": 4096}, {"chunk_size": 64},
    {"compression": CompressionType.LZ4}, {"compression": CompressionType.NONE},
    {"index_types": IndexType.NONE}, {"index_types": IndexType.CHUNK},
    {"index_types": IndexType.MESSAGE}, {"use_statistics": False},
    {"use_summary_offsets": False}, {"enable_crcs": False}, {"enable_data_crcs": True},
    {"shuffle": True}, {"shuffle": True, "chunk_size": 4096},
]
SUMMARY_GRID: list[dict[str, Any]] = [
    {"repeat_channels": rc, "repeat_schemas": rs, "use_statistics": st,
     "index_types": ix, "use_chunking": ch}
    for rc, rs, st, ix, ch in itertools.product(
        (True, False), (True, False), (True, False),
        (IndexType.ALL, IndexType.CHUNK, IndexType.NONE), (True, False))
]
"""Every combination of the options that decide what the summary section holds."""

VARIANTS = [{**DEFAULTS, **v} for v in ONE_AT_A_TIME + SUMMARY_GRID]


def _variant_id(v: dict[str, Any]) -> str:
    return ",".join(f"{k}={getattr(val, 'name', val)}" for k, val in v.items()
                    if DEFAULTS[k] != val) or "defaults"


def rewrite(src: Path, dst: Path, options: dict[str, Any]) -> Path:
    """Copy every schema, channel and message of MCAP ``src`` into ``dst`` with mcap's Writer.

    ``shuffle``: swap neighbouring messages pairwise, so log times run locally backwards
    (the specification does not require log-time order).
    """
    opts = dict(options)
    shuffle = opts.pop("shuffle")
    with src.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        records = list(reader.iter_messages(log_time_order=False))
    if shuffle:
        for i in range(0, len(records) - 1, 2):
            records[i], records[i + 1] = records[i + 1], records[i]
    with dst.open("wb") as out:
        w = Writer(out, **opts)
        w.start(profile="ros2", library="test rewrite")
        schema_ids = {sid: w.register_schema(s.name, s.encoding, s.data)
                      for sid, s in summary.schemas.items()}
        channel_ids = {cid: w.register_channel(c.topic, c.message_encoding,
                                               schema_ids[c.schema_id], c.metadata)
                       for cid, c in summary.channels.items()}
        for _schema, channel, message in records:
            w.add_message(channel_ids[channel.id], log_time=message.log_time,
                          data=message.data, publish_time=message.publish_time,
                          sequence=message.sequence)
        w.finish()
    return dst


def assert_same_telemetry(got: Telemetry, ref: Telemetry) -> None:
    """Bit-identical arrays and Range series, the same counts and the same warnings."""
    for name in ("t", "stamp_ns", "q", "qd", "effort", "imu_quat_xyzw", "gyro", "accel"):
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    for kind in ("corner_heights", "tire_compressions"):
        a, b = getattr(got, kind), getattr(ref, kind)
        assert sorted(a) == sorted(b), kind
        for k in a:
            np.testing.assert_array_equal(a[k].t, b[k].t)
            np.testing.assert_array_equal(a[k].range_m, b[k].range_m)
    assert got.metadata.message_counts == ref.metadata.message_counts
    assert got.metadata.dropped == ref.metadata.dropped
    assert got.metadata.lost == [] and got.metadata.salvaged == []


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory, streams: SensorStreams
              ) -> tuple[Path, Telemetry]:
    path = write_log(streams, tmp_path_factory.mktemp("ref") / "ref.mcap", "mcap")
    return path, ingest(path)


@pytest.mark.parametrize("options", VARIANTS, ids=_variant_id)
def test_mcap_writer_variant_ingests_identically(tmp_path: Path, options: dict[str, Any],
                                                 reference: tuple[Path, Telemetry]) -> None:
    src, ref = reference
    variant = rewrite(src, tmp_path / "variant.mcap", options)
    got = ingest(variant)
    assert_same_telemetry(got, ref)
    assert got.metadata.warnings == ref.metadata.warnings


def test_summary_without_channels_is_really_that_layout(tmp_path: Path,
                                                        reference: tuple[Path, Telemetry]
                                                        ) -> None:
    """Chunk indexes and statistics but no Channel/Schema records in the summary: mcap's own
    indexed reader cannot read it, ingest and inspect can."""
    from pipeline.ingest.inspect import inspect_log

    src, ref = reference
    options = {**DEFAULTS, "repeat_channels": False, "repeat_schemas": False}
    variant = rewrite(src, tmp_path / "no_channels.mcap", options)
    with variant.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    assert summary.channels == {} and summary.schemas == {}
    assert summary.chunk_indexes and summary.statistics is not None
    with variant.open("rb") as f, pytest.raises(KeyError):
        list(make_reader(f).iter_messages())
    assert_same_telemetry(ingest(variant), ref)
    info = inspect_log(variant)
    assert info["missing"] == []
    counts = {t["topic"]: t["count"] for t in info["topics"]}
    assert counts == ref.metadata.message_counts


ROSBAGS_CASES = [("ros1", "none"), ("ros1", "bz2"), ("ros1", "lz4"),
                 ("ros2-sqlite3", "none"), ("ros2-sqlite3", "file"),
                 ("ros2-sqlite3", "message"), ("ros2-mcap", "none"), ("ros2-mcap", "storage")]


def write_with_rosbags(streams: SensorStreams, path: Path, kind: str, compression: str) -> Path:
    """The streams as a bag written by rosbags' own writers under ``compression``."""
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import Writer as Writer2
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin

    from pipeline.logio.serialize import serialize_streams, typestore_for, write_order
    from pipeline.logio.topics import DEFAULT_TOPICS

    topics = {"joint_states": DEFAULT_TOPICS["joint_states"], "imu": DEFAULT_TOPICS["imu"]}
    out = serialize_streams(streams, topics, "ros1" if kind == "ros1" else "cdr")
    topic_idx, msg_idx = write_order(out)
    if kind == "ros1":
        w1 = Writer1(path)
        if compression != "none":
            w1.set_compression({"bz2": Writer1.CompressionFormat.BZ2,
                                "lz4": Writer1.CompressionFormat.LZ4}[compression])
        w1.chunk_threshold = 8192  # many small chunks
        with w1:
            conns = [w1.add_connection(t.topic, t.msgtype, msgdef=t.msgdef, md5sum=t.digest)
                     for t in out]
            for k, i in zip(topic_idx.tolist(), msg_idx.tolist(), strict=True):
                w1.write(conns[k], int(out[k].log_time_ns[i]), out[k].payloads[i])
        return path
    plugin = StoragePlugin.MCAP if kind == "ros2-mcap" else StoragePlugin.SQLITE3
    w2 = Writer2(path, version=8, storage_plugin=plugin)
    if compression != "none":
        w2.set_compression({"file": CompressionMode.FILE, "message": CompressionMode.MESSAGE,
                            "storage": CompressionMode.STORAGE}[compression],
                           CompressionFormat.ZSTD)
    ts = typestore_for("cdr")
    with w2:
        conns = [w2.add_connection(t.topic, t.msgtype, typestore=ts) for t in out]
        for k, i in zip(topic_idx.tolist(), msg_idx.tolist(), strict=True):
            w2.write(conns[k], int(out[k].log_time_ns[i]), out[k].payloads[i])
    return path


@pytest.mark.parametrize(("kind", "compression"), ROSBAGS_CASES)
def test_rosbags_writers_ingest_identically(tmp_path: Path, streams: SensorStreams, kind: str,
                                            compression: str,
                                            reference: tuple[Path, Telemetry]) -> None:
    _src, ref = reference
    only = SensorStreams(streams.joint_states, streams.imu)
    name = "log.bag" if kind == "ros1" else "bag"
    path = write_with_rosbags(only, tmp_path / name, kind, compression)
    got = ingest(path)
    for key in ("t", "stamp_ns", "q", "qd", "effort", "imu_quat_xyzw", "gyro", "accel"):
        np.testing.assert_array_equal(getattr(got, key), getattr(ref, key), err_msg=key)
    assert got.metadata.message_counts == {t: n for t, n in ref.metadata.message_counts.items()
                                           if t in ("/joint_states", "/imu/data")}


@pytest.mark.parametrize("options", [{**DEFAULTS, "chunk_size": 16384},
                                     {**DEFAULTS, "chunk_size": 16384, "shuffle": True},
                                     {**DEFAULTS, "chunk_size": 4096}],
                         ids=["strided", "shuffled", "small-chunks"])
def test_reader_payloads_are_the_records_bytes(tmp_path: Path, options: dict[str, Any],
                                               reference: tuple[Path, Telemetry]) -> None:
    """Every payload the reader yields (rows of a block or bytes) equals mcap's own reader's
    message data, in file order per topic; blocks are used for the fixed-size topics (the
    first chunk, which also holds the Channel records, is parsed record by record)."""
    from pipeline.ingest.formats import detect
    from pipeline.ingest.readers import open_source
    from pipeline.ingest.readers.base import PayloadBlock

    src, _ref = reference
    variant = rewrite(src, tmp_path / "v.mcap", options)
    with variant.open("rb") as f:
        expected: dict[str, list[bytes]] = {}
        for _s, channel, message in make_reader(f).iter_messages(log_time_order=False):
            expected.setdefault(channel.topic, []).append(message.data)
    got: dict[str, list[bytes]] = {}
    kinds: set[str] = set()
    source = open_source(detect(variant))
    for batch in source.batches(set(expected)):
        got.setdefault(batch.topic, []).extend(batch.payloads)
        if isinstance(batch.payloads, PayloadBlock):
            kinds.add(batch.topic)
    assert got == expected
    assert "/joint_states" in kinds
