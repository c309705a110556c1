"""Salvage reader for ROS 1 bags that rosbags cannot open (truncated, never closed, no index).

In: a ``.bag`` v2.0 whose index is missing or points past the end of the file. Out: the same
:class:`LogSource` interface as the other readers, from one sequential pass over the records
(bag header, connection records, chunks with their connection and message-data records),
stopping at the cut. What precedes the cut is read and reported as salvaged; a chunk that is
cut or fails to decompress is reported lost with the time range its header announces.

Record layout (ROS 1 bag format 2.0): ``u32 header_len``, header fields (``u32 len`` +
``name=value``), ``u32 data_len``, data. Ops: 0x02 message data, 0x05 chunk, 0x07 connection.
"""

from __future__ import annotations

import struct
from bz2 import decompress as bz2_decompress
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO

import numpy as np
from lz4.frame import decompress as lz4_decompress

from pipeline.ingest.errors import brief
from pipeline.ingest.formats import ROS1_MAGIC, DetectedLog
from pipeline.ingest.readers.base import (
    ProgressFn,
    RawBatch,
    ReadReport,
    TimeRange,
    TopicInfo,
    ns_to_s,
)

_U32 = struct.Struct("<I")
_BATCH = 8192
_OP_MSG, _OP_CHUNK, _OP_CONN = 0x02, 0x05, 0x07


class _Cut(Exception):
    """The file (or a chunk) ends inside a record."""


_DAMAGE = (_Cut, KeyError, IndexError, struct.error, UnicodeDecodeError, ValueError)
"""What malformed records raise while parsing; the pass stops there."""


def _fields(raw: bytes) -> dict[str, bytes]:
    out: dict[str, bytes] = {}
    pos = 0
    while pos + 4 <= len(raw):
        (n,) = _U32.unpack_from(raw, pos)
        item = raw[pos + 4:pos + 4 + n]
        if len(item) < n:
            raise _Cut("header field cut")
        name, _, value = item.partition(b"=")
        out[name.decode("ascii", "replace")] = value
        pos += 4 + n
    return out


def _records(buf: bytes) -> Iterator[tuple[dict[str, bytes], bytes]]:
    """(header fields, data) of the records packed in ``buf``."""
    pos, n = 0, len(buf)
    while pos < n:
        if pos + 4 > n:
            raise _Cut("record header length cut")
        (hlen,) = _U32.unpack_from(buf, pos)
        header = buf[pos + 4:pos + 4 + hlen]
        pos += 4 + hlen
        if len(header) < hlen or pos + 4 > n:
            raise _Cut("record header cut")
        (dlen,) = _U32.unpack_from(buf, pos)
        data = buf[pos + 4:pos + 4 + dlen]
        if len(data) < dlen:
            raise _Cut("record data cut")
        pos += 4 + dlen
        yield _fields(header), data


def _time_ns(value: bytes) -> int:
    sec, nsec = struct.unpack("<II", value[:8])
    return sec * 1_000_000_000 + nsec


def _read_record(f: IO[bytes]) -> tuple[dict[str, bytes], bytes] | None:
    head = f.read(4)
    if not head:
        return None
    if len(head) < 4:
        raise _Cut("file cut in a record length")
    (hlen,) = _U32.unpack(head)
    header = f.read(hlen)
    dl = f.read(4)
    if len(header) < hlen or len(dl) < 4:
        raise _Cut("file cut in a record header")
    (dlen,) = _U32.unpack(dl)
    data = f.read(dlen)
    if len(data) < dlen:
        raise _Cut(f"file cut in a record's data ({len(data)} of {dlen} bytes)")
    return _fields(header), data


class Ros1SalvageSource:
    """Sequential reader of an unindexed ROS 1 bag (see the module docstring)."""

    def __init__(self, log: DetectedLog, why: str) -> None:
        self.log = log
        self.fmt = "ros1 (unindexed: salvaged)"
        self.report = ReadReport()
        self.why = why
        self._conns: dict[int, TopicInfo] = {}
        self._scanned = False
        self._scan_conns()

    def _conn(self, fields: dict[str, bytes], data: bytes) -> None:
        cid = _U32.unpack(fields["conn"][:4])[0]
        if cid in self._conns:
            return
        info = _fields(data)
        msgtype = info.get("type", b"").decode("utf-8", "replace")
        parts = msgtype.split("/")
        self._conns[cid] = TopicInfo(
            topic=fields.get("topic", info.get("topic", b"")).decode("utf-8", "replace"),
            msgtype=f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else msgtype,
            encoding="ros1", msgdef=info.get("message_definition", b"").decode(
                "utf-8", "replace"), count=0)

    def _scan_conns(self) -> None:
        for _ in self._pass(None, payloads=False):
            pass
        self._scanned = True

    def topics(self) -> list[TopicInfo]:
        """Topics from the connection records before the cut (counts from the same pass)."""
        return sorted({i.topic: i for i in self._conns.values()}.values(), key=lambda t: t.topic)

    def scan(self, progress: ProgressFn | None = None) -> list[TopicInfo]:
        """Topics with counts and log times."""
        times: dict[str, list[np.ndarray]] = {}
        for batch in self._pass(None, payloads=False):
            times.setdefault(batch.topic, []).append(batch.log_time_ns)
        out = []
        for info in self.topics():
            arr = (np.concatenate(times[info.topic]) if info.topic in times
                   else np.zeros(0, np.int64))
            info.count, info.log_times_ns = int(arr.size), arr
            info.first_ns = int(arr.min()) if arr.size else None
            info.last_ns = int(arr.max()) if arr.size else None
            out.append(info)
        return out

    def batches(self, topics: set[str], progress: ProgressFn | None = None
                ) -> Iterator[RawBatch]:
        """Messages of ``topics`` in file order."""
        total = sum(i.count or 0 for i in self._conns.values() if i.topic in topics)
        done = 0
        for batch in self._pass(topics, payloads=True):
            done += batch.log_time_ns.size
            if progress is not None:
                progress(done, total)
            yield batch

    def _pass(self, topics: set[str] | None, *, payloads: bool) -> Iterator[RawBatch]:
        logs: dict[int, list[int]] = {}
        data: dict[int, list[bytes]] = {}
        first: int | None = None
        last: int | None = None
        counting = not self._scanned
        path: Path = self.log.path

        def wanted(cid: int) -> bool:
            info = self._conns.get(cid)
            return info is not None and (topics is None or info.topic in topics)

        def take(fields: dict[str, bytes], body: bytes) -> RawBatch | None:
            nonlocal first, last
            cid = _U32.unpack(fields["conn"][:4])[0]
            if counting and cid in self._conns:
                self._conns[cid].count = (self._conns[cid].count or 0) + 1
            if not wanted(cid):
                return None
            t = _time_ns(fields["time"])
            first = t if first is None else min(first, t)
            last = t if last is None else max(last, t)
            logs.setdefault(cid, []).append(t)
            if payloads:
                data.setdefault(cid, []).append(body)
            if len(logs[cid]) >= _BATCH:
                return RawBatch(self._conns[cid].topic, np.asarray(logs.pop(cid), np.int64),
                                data.pop(cid, []))
            return None

        with path.open("rb") as f:
            f.seek(len(ROS1_MAGIC))
            while True:
                offset = f.tell()
                try:
                    rec = _read_record(f)
                    if rec is None:
                        if counting:
                            self._cut(offset, "the file ends without an index", first, last,
                                      quiet=False)
                        break
                    fields, body = rec
                    op = fields.get("op", b"\x00")[:1] or b"\x00"
                    staged: list[RawBatch] = []
                    if op[0] == _OP_CONN:
                        self._conn(fields, body)
                    elif op[0] == _OP_MSG:
                        batch = take(fields, body)
                        staged = [batch] if batch is not None else []
                    elif op[0] == _OP_CHUNK:
                        staged = list(self._chunk(fields, body, offset, take, report=counting))
                except _DAMAGE as err:
                    self._cut(offset, f"{brief(err)}", first, last,
                              quiet=not counting)
                    break
                yield from staged
        for cid in list(logs):
            yield RawBatch(self._conns[cid].topic, np.asarray(logs.pop(cid), np.int64),
                           data.pop(cid, []))

    def _chunk(self, fields: dict[str, bytes], body: bytes, offset: int,
               take: Callable[[dict[str, bytes], bytes], RawBatch | None],
               *, report: bool) -> Iterator[RawBatch]:
        comp = fields.get("compression", b"none").decode("ascii", "replace")
        try:
            raw = {"none": bytes, "bz2": bz2_decompress, "lz4": lz4_decompress}[comp](body)
            records = list(_records(raw))
            for rec_fields, _ in records:
                if rec_fields.get("op", b"")[:1] == bytes([_OP_MSG]):
                    _U32.unpack(rec_fields["conn"][:4])
                    _time_ns(rec_fields["time"])
        except Exception as err:  # a damaged chunk: skip it, note it once
            if report:
                self.report.lost.append(TimeRange(float("nan"), float("nan"), (),
                                                  f"damaged chunk at byte {offset}: {brief(err)}"))
                self.report.warnings.append(f"{self.log.path}: damaged chunk at byte {offset} "
                                            f"({type(err).__name__}); its messages are lost")
            return
        for rec_fields, rec_body in records:
            op = rec_fields.get("op", b"\x00")[0]
            if op == _OP_CONN:
                self._conn(rec_fields, rec_body)
            elif op == _OP_MSG:
                batch = take(rec_fields, rec_body)
                if batch is not None:
                    yield batch

    def _cut(self, offset: int, why: str, first: int | None, last: int | None, *,
             quiet: bool) -> None:
        if quiet:  # reported by the first pass already
            return
        if last is None:
            self.report.warnings.append(
                f"{self.log.path}: ROS 1 bag without a usable index ({self.why}); the "
                f"sequential pass stopped at byte {offset} ({why}) before any message")
            return
        self.report.salvaged.append(TimeRange(ns_to_s(first or last), ns_to_s(last), (),
                                              f"read sequentially before byte {offset}"))
        self.report.lost.append(TimeRange(ns_to_s(last), float("inf"), (),
                                          f"truncated: {why}"))
        self.report.warnings.append(
            f"{self.log.path}: ROS 1 bag without a usable index ({self.why}); read "
            f"sequentially up to log time {ns_to_s(last):.3f} s, the rest is lost ({why}); "
            "`rosbag reindex` a copy to check")
