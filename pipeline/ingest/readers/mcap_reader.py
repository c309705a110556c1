"""MCAP reader (plain ``.mcap`` files, ros1 or ros2 profile, and rosbag2 mcap storage).

In: the storage files of a :class:`pipeline.ingest.formats.DetectedLog`. Out: topics and
:class:`RawBatch` es of serialised messages, plus a :class:`ReadReport`.

One sequential (non-seeking) pass over the data section, record by record, with the summary
section (when the file has an intact footer) used for channel lists, counts, chunk time ranges
and resynchronisation. CRCs are validated: each chunk's uncompressed CRC and the data-section
CRC. A chunk that fails to decompress, fails its CRC or holds malformed records is dropped and
its log-time range reported as lost; reading continues with the next chunk. A file cut short is
read up to the cut and the readable range reported as salvaged. Record layouts follow the MCAP
specification; Schema, Channel and Chunk records are parsed with ``mcap.records``.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator, Sequence
from io import BytesIO
from pathlib import Path
from typing import IO

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, ChunkIndex, Schema
from mcap.stream_reader import get_chunk_data_stream

from pipeline.ingest.errors import UnreadableLogError, brief
from pipeline.ingest.formats import MCAP_MAGIC, DetectedLog
from pipeline.ingest.readers.base import (
    PayloadBlock,
    ProgressFn,
    RawBatch,
    ReadReport,
    TimeRange,
    TopicInfo,
    join_payloads,
    ns_to_s,
    scanned_topics,
)
from pipeline.ingest.readers.mcap_index import Staged, locate_messages

_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_OP_MESSAGE_INDEX = 0x07
_OP_DATA_END = 0x0F
_BATCH = 8192
_MSG_HEAD = struct.Struct("<HIQQ")


def normalize_msgtype(name: str) -> str:
    """``pkg/Type`` (ROS 1 style) -> ``pkg/msg/Type``; already normalised names unchanged."""
    parts = name.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else name


class _ChunkDamage(Exception):
    """A chunk whose content cannot be trusted."""


class _FileState:
    """Per-file schema/channel tables (ids are file-local) and the summary, if intact."""

    def __init__(self, path: Path, f: IO[bytes]) -> None:
        self.path = path
        self.size = path.stat().st_size
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.chunk_indexes: list[ChunkIndex] = []
        self.counts: dict[int, int] = {}
        self.profile = ""
        self.summary_ok = False
        self.channels_complete = False
        try:
            summary = SeekingReader(f, validate_crcs=True).get_summary()
        except Exception:  # any damage in the footer/summary: fall back to the pass alone
            summary = None
        if summary is not None:
            self.summary_ok = True
            self.schemas.update(summary.schemas)
            self.channels.update(summary.channels)
            self.chunk_indexes = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
            declared = 0
            if summary.statistics is not None:
                self.counts = dict(summary.statistics.channel_message_counts)
                declared = summary.statistics.channel_count
            self.channels_complete = self._summary_declares_all(declared)
        f.seek(0)

    def _summary_declares_all(self, channel_count: int) -> bool:
        """Whether the summary holds every Channel (and its Schema) the file uses.

        The MCAP specification makes the summary's copies of Channel and Schema records
        optional (``repeat_channels=False`` / ``repeat_schemas=False`` in mcap's Writer): a
        summary may index chunks and count messages of channels it does not declare. Then the
        records are read from the data section in a full pass (:meth:`McapSource.topics`).
        A summary without any Channel is taken as such (a log without channels holds no
        message, and its pass is short).
        """
        used = set(self.counts)
        for index in self.chunk_indexes:
            used.update(index.message_index_offsets)
        if (not self.channels or not used <= set(self.channels)
                or channel_count > len(self.channels)):
            return False
        return all(ch.schema_id == 0 or ch.schema_id in self.schemas
                   for ch in self.channels.values())


class McapSource:
    """Reads one or more MCAP files as one log (see the module docstring)."""

    def __init__(self, log: DetectedLog) -> None:
        self.log = log
        self.fmt = log.fmt
        self.report = ReadReport()
        self._files: list[_FileState] = []
        for path in log.files:
            with path.open("rb") as f:
                state = _FileState(path, f)
                if f.read(8) != MCAP_MAGIC:
                    raise UnreadableLogError(f"{path}: no MCAP magic", path=path)
                state.profile = self._read_profile(f, path)
            self._files.append(state)
        if log.fmt == "mcap":
            self.fmt = f"mcap ({self._files[0].profile or 'no'} profile)"

    @staticmethod
    def _read_profile(f: IO[bytes], path: Path) -> str:
        head = f.read(9)
        if len(head) < 9 or head[0] != _OP_HEADER:
            raise UnreadableLogError(
                f"{path}: MCAP header record missing or cut; the file is damaged at its start",
                path=path)
        body = f.read(min(struct.unpack_from("<Q", head, 1)[0], 1 << 16))
        if len(body) < 4:
            return ""
        n = struct.unpack_from("<I", body, 0)[0]
        return body[4:4 + n].decode("utf-8", "replace")

    # ----------------------------------------------------------------- topics
    def _topic_infos(self) -> dict[str, TopicInfo]:
        infos: dict[str, TopicInfo] = {}
        for state in self._files:
            for cid, ch in state.channels.items():
                schema = state.schemas.get(ch.schema_id)
                info = infos.get(ch.topic)
                if info is None:
                    fmt = "idl" if schema is not None and schema.encoding.endswith("idl") else "msg"
                    info = TopicInfo(
                        topic=ch.topic,
                        msgtype=normalize_msgtype(schema.name) if schema else "",
                        encoding=ch.message_encoding,
                        msgdef=schema.data.decode("utf-8", "replace") if schema else "",
                        msgdef_format=fmt,
                        count=0 if state.summary_ok else None,
                    )
                    infos[ch.topic] = info
                if state.summary_ok and info.count is not None:
                    info.count += state.counts.get(cid, 0)
                else:
                    info.count = None
        return infos

    def topics(self) -> list[TopicInfo]:
        """Topics known before reading: from the summary when it declares every channel and
        schema, else from a full pass over the data section (which holds those records)."""
        if not all(s.summary_ok and s.channels_complete for s in self._files):
            return self.scan()
        return sorted(self._topic_infos().values(), key=lambda t: t.topic)

    def scan(self, progress: ProgressFn | None = None) -> list[TopicInfo]:
        """Full pass: counts and log times of every topic."""
        return scanned_topics(self._iter(None, progress, payloads=False), self._topic_infos)

    def batches(self, topics: set[str], progress: ProgressFn | None = None
                ) -> Iterator[RawBatch]:
        """Messages of ``topics``, in file order, at most 8192 per batch."""
        return self._iter(topics, progress, payloads=True)

    # --------------------------------------------------------------- reading
    def _iter(self, topics: set[str] | None, progress: ProgressFn | None, *, payloads: bool
              ) -> Iterator[RawBatch]:
        total = 0
        if all(s.summary_ok for s in self._files):
            total = sum(i.count or 0 for t, i in self._topic_infos().items()
                        if topics is None or t in topics)
        done = 0
        for state in self._files:
            for batch in _FilePass(state, topics, payloads, self.report).run():
                done += batch.log_time_ns.size
                if progress is not None:
                    progress(done, total)
                yield batch


class _FilePass:
    """One sequential pass over one MCAP file's data section."""

    def __init__(self, state: _FileState, topics: set[str] | None, payloads: bool,
                 report: ReadReport) -> None:
        self.state = state
        self.topics = topics
        self.payloads = payloads
        self.report = report
        self.logs: dict[int, list[int]] = {}
        self.data: dict[int, list[Sequence[bytes]]] = {}  # parts, joined at the flush
        self.first_ns: int | None = None
        self.last_ns: int | None = None
        self.chunk_at = {c.chunk_start_offset: c for c in state.chunk_indexes}
        self.undeclared = 0

    def _wanted(self, cid: int) -> bool:
        ch = self.state.channels.get(cid)
        if ch is None:
            return False
        return self.topics is None or ch.topic in self.topics

    def _flush(self, cid: int) -> RawBatch:
        logs = np.asarray(self.logs.pop(cid), dtype=np.uint64).astype(np.int64)  # u64 on disk
        data = join_payloads(self.data.pop(cid, []))
        return RawBatch(self.state.channels[cid].topic, logs, data)

    def _add(self, cid: int, log: int, payload: bytes) -> RawBatch | None:
        self.logs.setdefault(cid, []).append(log)
        if self.payloads:
            parts = self.data.setdefault(cid, [])
            if not parts or not isinstance(parts[-1], list):
                parts.append([])
            last = parts[-1]
            assert isinstance(last, list)
            last.append(payload)
        self.first_ns = log if self.first_ns is None else min(self.first_ns, log)
        self.last_ns = log if self.last_ns is None else max(self.last_ns, log)
        return self._flush(cid) if len(self.logs[cid]) >= _BATCH else None

    def _chunk_topics(self, index: ChunkIndex | None) -> tuple[str, ...]:
        if index is None or not index.message_index_offsets:
            return ()
        return tuple(sorted({self.state.channels[c].topic for c in index.message_index_offsets
                             if c in self.state.channels}))

    def _lose(self, start: int | None, end: int | None, topics: tuple[str, ...],
              reason: str) -> None:
        s = ns_to_s(start) if start is not None else float("nan")
        e = ns_to_s(end) if end is not None else float("nan")
        lost = TimeRange(s, e, topics, reason)
        self.report.lost.append(lost)
        self.report.warnings.append(f"{self.state.path}: lost {lost.describe()}")

    def _chunk(self, body: bytes, offset: int, indexes: list[bytes] | None = None
               ) -> Iterator[RawBatch]:
        index = self.chunk_at.get(offset)
        ids = index.message_index_offsets if index is not None else {}
        if ids and all(c in self.state.channels for c in ids) and not any(
                self.topics is None or self.state.channels[c].topic in self.topics for c in ids):
            return
        chunk: Chunk | None = None
        try:
            chunk = Chunk.read(ReadDataStream(BytesIO(body)))
            stream, length = get_chunk_data_stream(chunk, validate_crc=True)
            buf = stream.read(length)
            wanted = {c for c in self.state.channels if self._wanted(c)}
            staged = (locate_messages(buf, indexes or [], self.state.channels, wanted,
                                      self.payloads) or self._parse_chunk(buf))
        except Exception as err:  # decompression, CRC or layout: the chunk is lost
            start_ns = chunk.message_start_time if chunk else (
                index.message_start_time if index else None)
            end_ns = chunk.message_end_time if chunk else (
                index.message_end_time if index else None)
            self._lose(start_ns, end_ns, self._chunk_topics(index),
                       f"damaged chunk at byte {offset} ({brief(err)})")
            return
        for cid, (logs, data) in staged.items():
            if not logs:
                continue
            lo, hi = min(logs), max(logs)
            self.first_ns = lo if self.first_ns is None else min(self.first_ns, lo)
            self.last_ns = hi if self.last_ns is None else max(self.last_ns, hi)
            if isinstance(data, PayloadBlock):  # a chunk's block is a batch of its own
                if cid in self.logs:
                    yield self._flush(cid)
                yield RawBatch(self.state.channels[cid].topic,
                               np.asarray(logs, dtype=np.uint64).astype(np.int64), data)
                continue
            self.logs.setdefault(cid, []).extend(logs)
            if self.payloads:
                self.data.setdefault(cid, []).append(data)
            if len(self.logs[cid]) >= _BATCH:
                yield self._flush(cid)

    def _parse_chunk(self, buf: bytes) -> Staged:
        """Wanted messages of a decompressed chunk, per channel id (file order)."""
        staged: dict[int, tuple[list[int], list[bytes]]] = {}
        wanted: dict[int, bool] = {}
        unpack_len = struct.Struct("<Q").unpack_from
        unpack_msg = _MSG_HEAD.unpack_from
        payloads = self.payloads
        pos, n = 0, len(buf)
        while pos < n:
            if pos + 9 > n:
                raise _ChunkDamage(f"record header cut at chunk byte {pos}")
            op = buf[pos]
            end = pos + 9 + unpack_len(buf, pos + 1)[0]
            if end > n:
                raise _ChunkDamage(f"record at chunk byte {pos} overruns the chunk")
            if op == _OP_MESSAGE:
                cid, _seq, log, _pub = unpack_msg(buf, pos + 9)
                ok = wanted.get(cid)
                if ok is None:
                    ok = wanted[cid] = self._wanted(cid)
                    if ok:
                        staged.setdefault(cid, ([], []))
                if ok:
                    lst = staged[cid]
                    lst[0].append(log)
                    if payloads:
                        lst[1].append(buf[pos + 31:end])
                elif cid not in self.state.channels:
                    self.undeclared += 1
            elif op in (_OP_SCHEMA, _OP_CHANNEL):
                self._meta_record(op, buf[pos + 9:end])
                wanted.clear()
            pos = end
        return {cid: (logs, data) for cid, (logs, data) in staged.items()}

    def _meta_record(self, op: int, body: bytes) -> None:
        stream = ReadDataStream(BytesIO(body))
        if op == _OP_SCHEMA:
            schema = Schema.read(stream)
            self.state.schemas.setdefault(schema.id, schema)
        else:
            channel = Channel.read(stream)
            self.state.channels.setdefault(channel.id, channel)

    def _resync(self, offset: int) -> int | None:
        later = [c.chunk_start_offset for c in self.state.chunk_indexes
                 if c.chunk_start_offset > offset]
        return min(later) if later else None

    def run(self) -> Iterator[RawBatch]:
        state = self.state
        crc = 0
        crc_valid = True
        with state.path.open("rb") as f:
            magic = f.read(8)
            crc = zlib.crc32(magic)
            offset = 8
            pending: tuple[bytes, int] | None = None  # a chunk waiting for its message indexes
            indexes: list[bytes] = []
            while True:
                head = f.read(9)
                if pending is not None:
                    if (len(head) == 9 and head[0] == _OP_MESSAGE_INDEX and
                            struct.unpack_from("<Q", head, 1)[0] <= state.size - offset - 9):
                        body = f.read(struct.unpack_from("<Q", head, 1)[0])
                        crc = zlib.crc32(body, zlib.crc32(head, crc))
                        indexes.append(body)
                        offset += 9 + len(body)
                        continue
                    yield from self._chunk(pending[0], pending[1], indexes)
                    pending, indexes = None, []
                if len(head) == 0:
                    self._truncated(offset, "the file ends without a footer")
                    break
                if len(head) < 9:
                    self._truncated(offset, "the file is cut inside a record header")
                    break
                op = head[0]
                (length,) = struct.unpack_from("<Q", head, 1)
                if length > state.size - offset - 9:
                    target = self._resync(offset) if state.summary_ok else None
                    if target is None:
                        self._truncated(offset, f"record at byte {offset} claims {length} bytes,"
                                        " past the end of the file")
                        break
                    index = self.chunk_at.get(offset)
                    self._lose(index.message_start_time if index else None,
                               index.message_end_time if index else None,
                               self._chunk_topics(index),
                               f"unreadable record at byte {offset}; resumed at byte {target}")
                    crc_valid = False
                    f.seek(target)
                    offset = target
                    continue
                body = f.read(length)
                if op == _OP_DATA_END:
                    expected = struct.unpack_from("<I", body, 0)[0] if len(body) >= 4 else 0
                    if crc_valid and expected and expected != crc:
                        self.report.warnings.append(
                            f"{state.path}: data-section CRC mismatch; see lost ranges")
                    break
                crc = zlib.crc32(body, zlib.crc32(head, crc))
                if op == _OP_CHUNK:
                    pending = (body, offset)
                elif op == _OP_MESSAGE:
                    cid, _seq, log, _pub = _MSG_HEAD.unpack_from(body, 0)
                    if cid not in state.channels:
                        self.undeclared += 1
                    elif self._wanted(cid):
                        batch = self._add(cid, log, body[22:] if self.payloads else b"")
                        if batch is not None:
                            yield batch
                elif op in (_OP_SCHEMA, _OP_CHANNEL):
                    self._meta_record(op, body)
                elif op == _OP_FOOTER:
                    break
                offset += 9 + length
        for cid in list(self.logs):
            yield self._flush(cid)
        if self.undeclared:
            self.report.warnings.append(
                f"{state.path}: {self.undeclared} messages on channel ids that no Channel record "
                "declares were skipped (no topic or type is known for them)")

    def _truncated(self, offset: int, why: str) -> None:
        first = ns_to_s(self.first_ns) if self.first_ns is not None else float("nan")
        last = ns_to_s(self.last_ns) if self.last_ns is not None else float("nan")
        salvaged = TimeRange(first, last, (), f"read before the cut at byte {offset}")
        self.report.salvaged.append(salvaged)
        self.report.lost.append(TimeRange(last, float("inf"), (), f"truncated: {why}"))
        got = (f"messages up to log time {last:.3f} s were read, everything after is lost"
               if self.last_ns is not None else "no message precedes the cut")
        self.report.warnings.append(f"{self.state.path}: truncated at byte {offset} ({why}); {got}")

