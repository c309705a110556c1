"""Damaged and truncated logs: what can be read is read, the rest is reported or refused."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader, breakup_chunk

from pipeline.ingest import ingest
from pipeline.ingest.errors import IngestError, UnreadableLogError
from pipeline.logio import SensorStreams, write_log


def _chunks(path: Path) -> list:
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)


def test_damaged_chunk_loses_only_that_chunk(tmp_path: Path, streams: SensorStreams) -> None:
    path = write_log(streams, tmp_path / "x.mcap", "mcap", chunk_size=8192)
    chunks = _chunks(path)
    assert len(chunks) >= 6
    victim = chunks[len(chunks) // 2]
    data = bytearray(path.read_bytes())
    with path.open("rb") as f:  # which joint-state messages the victim holds (by sequence)
        f.seek(victim.chunk_start_offset)
        chunk = next(iter(StreamReader(f, skip_magic=True, emit_chunks=True).records))
    js_channel = next(c.id for c in make_reader(path.open("rb")).get_summary().channels.values()
                      if c.topic == "/joint_states")
    in_victim = [r.sequence for r in breakup_chunk(chunk)
                 if isinstance(r, Message) and r.channel_id == js_channel]
    # Chunk record: op(1) len(8) start(8) end(8) size(8) crc(4) "zstd"(4+4) records_len(8)
    first_byte = victim.chunk_start_offset + 9 + 8 + 8 + 8 + 4 + 8 + 8
    for k in range(40, 60):
        data[first_byte + k] ^= 0xFF
    path.write_bytes(bytes(data))
    tel = ingest(path)
    lost = np.zeros(len(streams.joint_states), dtype=bool)
    lost[in_victim] = True
    assert 0 < lost.sum() < lost.size
    np.testing.assert_array_equal(tel.q, streams.joint_states.position[~lost])
    meta = tel.metadata
    assert len(meta.lost) == 1
    assert meta.lost[0].start_s == pytest.approx(victim.message_start_time * 1e-9)
    assert meta.lost[0].end_s == pytest.approx(victim.message_end_time * 1e-9)
    text = " ".join(meta.warnings)
    assert f"{victim.message_start_time * 1e-9:.3f}" in text and "damaged chunk" in text
    assert any("gap" in w for w in meta.warnings)  # the hole shows in the stamps too


def test_truncated_mcap_reads_the_prefix(tmp_path: Path, streams: SensorStreams) -> None:
    full = write_log(streams, tmp_path / "full.mcap", "mcap", chunk_size=8192)
    cut = tmp_path / "cut.mcap"
    data = full.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.6)])
    tel = ingest(cut)
    n = len(tel)
    assert 0.3 * len(streams.joint_states) < n < 0.7 * len(streams.joint_states)
    np.testing.assert_array_equal(tel.q, streams.joint_states.position[:n])
    meta = tel.metadata
    assert meta.salvaged and meta.lost and meta.lost[-1].end_s == float("inf")
    assert any("truncated at byte" in w for w in meta.warnings)
    assert meta.salvaged[0].end_s == pytest.approx(meta.lost[-1].start_s)


@pytest.mark.parametrize("compression", ["none", "lz4", "bz2"])
def test_truncated_ros1_bag_reads_the_prefix(tmp_path: Path, streams: SensorStreams,
                                             compression: str) -> None:
    full = write_log(streams, tmp_path / "full.bag", "ros1", compression=compression,
                     chunk_size=8192)
    cut = tmp_path / "cut.bag"
    cut.write_bytes(full.read_bytes()[: int(full.stat().st_size * 0.6)])
    tel = ingest(cut)
    n = len(tel)
    assert 0.3 * len(streams.joint_states) < n < 0.7 * len(streams.joint_states)
    np.testing.assert_array_equal(tel.q, streams.joint_states.position[:n])
    assert tel.metadata.format == "ros1 (unindexed: salvaged)"
    assert tel.metadata.salvaged and tel.metadata.lost[-1].end_s == float("inf")
    assert any("without a usable index" in w for w in tel.metadata.warnings)


def test_ros1_bag_cut_in_its_header_is_a_clear_error(tmp_path: Path,
                                                     streams: SensorStreams) -> None:
    full = write_log(streams, tmp_path / "full.bag", "ros1")
    cut = tmp_path / "cut.bag"
    cut.write_bytes(full.read_bytes()[:200])
    with pytest.raises(UnreadableLogError, match=re.escape(str(cut)) + ".*rosbag reindex"):
        ingest(cut)


def test_truncated_sqlite_bag_partial_or_clear_error(tmp_path: Path,
                                                     streams: SensorStreams) -> None:
    bag = write_log(streams, tmp_path / "bag", "ros2", compression="none")
    db = next(bag.glob("*.db3"))
    db.write_bytes(db.read_bytes()[: int(db.stat().st_size * 0.6)])
    try:
        tel = ingest(bag)
    except IngestError as err:
        assert str(bag) in str(err)
        assert "\n" not in str(err)
    else:
        assert len(tel) <= len(streams.joint_states)
        if len(tel) < len(streams.joint_states):
            assert tel.metadata.lost or tel.metadata.warnings


def test_garbage_file_is_unknown_format(tmp_path: Path) -> None:
    from pipeline.ingest.errors import LogNotFoundError, UnknownFormatError

    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a log at all" * 10)
    with pytest.raises(UnknownFormatError, match="not an MCAP file"):
        ingest(junk)
    with pytest.raises(LogNotFoundError, match="no such file"):
        ingest(tmp_path / "missing.mcap")


def test_mcap_without_summary_streams(tmp_path: Path, streams: SensorStreams) -> None:
    """Cut exactly at the DataEnd record: no summary, every message still read."""
    full = write_log(streams, tmp_path / "full.mcap", "mcap")
    data = full.read_bytes()
    with full.open("rb") as f:
        footer_at = make_reader(f).get_summary()
    assert footer_at is not None
    end = max(c.chunk_start_offset + c.chunk_length for c in _chunks(full))
    cut = tmp_path / "nosummary.mcap"
    cut.write_bytes(data[:end])
    shutil.copy(cut, tmp_path / "copy.mcap")
    tel = ingest(cut)
    np.testing.assert_array_equal(tel.q, streams.joint_states.position)
    assert any("truncated" in w for w in tel.metadata.warnings)


def test_broken_chunk_length_resyncs_on_the_summary(tmp_path: Path,
                                                     streams: SensorStreams) -> None:
    path = write_log(streams, tmp_path / "x.mcap", "mcap", chunk_size=8192)
    chunks = _chunks(path)
    victim = chunks[2]
    data = bytearray(path.read_bytes())
    data[victim.chunk_start_offset + 1:victim.chunk_start_offset + 9] = b"\xff" * 8
    path.write_bytes(bytes(data))
    tel = ingest(path)
    meta = tel.metadata
    assert len(meta.lost) == 1 and "resumed at byte" in meta.lost[0].reason
    assert meta.lost[0].start_s == pytest.approx(victim.message_start_time * 1e-9)
    assert 0 < len(tel) < len(streams.joint_states)


def test_damaged_summary_falls_back_to_the_data_section(tmp_path: Path,
                                                        streams: SensorStreams) -> None:
    path = write_log(streams, tmp_path / "x.mcap", "mcap", chunk_size=8192)
    data = bytearray(path.read_bytes())
    footer = len(data) - 8 - 29  # Footer record: op, len, summary_start, offset_start, crc
    summary_start = int.from_bytes(data[footer + 9:footer + 17], "little")
    assert 0 < summary_start < footer
    for k in range(summary_start, footer):  # the whole summary section
        data[k] ^= 0x5A
    path.write_bytes(bytes(data))
    tel = ingest(path)
    np.testing.assert_array_equal(tel.q, streams.joint_states.position)
    assert tel.metadata.lost == []


def test_bad_or_missing_message_indexes_fall_back_to_record_parsing(
        tmp_path: Path, streams: SensorStreams) -> None:
    from mcap.writer import IndexType, Writer

    clean = write_log(streams, tmp_path / "clean.mcap", "mcap", chunk_size=8192)
    data = bytearray(clean.read_bytes())
    victim = _chunks(clean)[3]
    # the first MessageIndex record after the chunk: op 0x07, len, channel u16, bytes u32, pairs
    at = victim.chunk_start_offset + victim.chunk_length
    assert data[at] == 0x07
    data[at + 9 + 6 + 8:at + 9 + 6 + 16] = (12345).to_bytes(8, "little")  # a wrong offset
    bad = tmp_path / "bad_index.mcap"
    bad.write_bytes(bytes(data))
    tel = ingest(bad)
    np.testing.assert_array_equal(tel.q, streams.joint_states.position)
    assert tel.metadata.lost == []
    assert any("data-section CRC mismatch" in w for w in tel.metadata.warnings)

    plain = tmp_path / "noindex.mcap"  # the same messages, no MessageIndex records at all
    with clean.open("rb") as src, plain.open("wb") as f:
        w = Writer(f, chunk_size=8192, index_types=IndexType.NONE)
        w.start("ros2", "test")
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        for schema, channel, message in make_reader(src).iter_messages(log_time_order=False):
            assert schema is not None
            if schema.id not in schemas:
                schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = w.register_channel(channel.topic,
                                                          channel.message_encoding,
                                                          schemas[schema.id])
            w.add_message(channels[channel.id], message.log_time, message.data,
                          message.publish_time, message.sequence)
        w.finish()
    tel = ingest(plain)
    np.testing.assert_array_equal(tel.q, streams.joint_states.position)
    assert tel.metadata.warnings == []
