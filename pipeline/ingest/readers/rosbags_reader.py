"""ROS 1 bags and ROS 2 sqlite3 bag directories, read through rosbags' readers.

In: a :class:`pipeline.ingest.formats.DetectedLog` of format ``ros1`` or ``ros2-sqlite3``.
Out: topics (with the connection's embedded definitions) and :class:`RawBatch` es of raw
messages (ROS 1 wire format or CDR; rosbag2 per-message compression already undone).

Damage: a ROS 1 bag without a readable index (truncated or never closed) cannot be read by
rosbags and raises :class:`UnreadableLogError` saying to run ``rosbag reindex``;
:func:`pipeline.ingest.readers.open_source` then tries the sequential salvage reader
(:mod:`pipeline.ingest.readers.ros1_salvage`). A sqlite3 bag
whose database breaks part-way keeps the messages read before the break; the rest is reported
lost. A database broken from the start raises :class:`UnreadableLogError`.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Iterator
from typing import Any

import numpy as np
from rosbags.interfaces import Connection, MessageDefinitionFormat
from rosbags.rosbag1 import Reader as Reader1
from rosbags.rosbag2 import Reader as Reader2

from pipeline.ingest.errors import UnreadableLogError, brief
from pipeline.ingest.formats import DetectedLog
from pipeline.ingest.readers.base import (
    ProgressFn,
    RawBatch,
    ReadReport,
    TimeRange,
    TopicInfo,
    ns_to_s,
    scanned_topics,
)

_BATCH = 8192


class RosbagsSource:
    """A ROS 1 bag or ROS 2 sqlite3 bag (see the module docstring)."""

    def __init__(self, log: DetectedLog) -> None:
        self.log = log
        self.fmt = log.fmt
        self.report = ReadReport()
        self._reader: Any = self._open()
        with self._reader:
            self._connections: list[Connection] = list(self._reader.connections)

    def _open(self) -> Any:
        path = self.log.path
        hint = ("run `rosbag reindex` on a copy" if self.log.fmt == "ros1"
                else "check the .db3 (sqlite3 `.recover`) and metadata.yaml")
        try:
            reader = Reader1(path) if self.log.fmt == "ros1" else Reader2(path)
            with reader:
                pass
        except Exception as err:  # rosbags ReaderError, sqlite3.DatabaseError, OSError, ...
            raise UnreadableLogError(
                f"{path}: cannot open the {self.log.fmt} log ({brief(err)}); "
                f"it may be truncated or damaged: {hint}", path=path) from err
        return reader

    def _encoding(self, conn: Connection) -> str:
        if self.log.fmt == "ros1":
            return "ros1"
        return str(getattr(conn.ext, "serialization_format", "cdr") or "cdr")

    def topics(self) -> list[TopicInfo]:
        """One entry per topic; counts from the bag's index or metadata."""
        infos: dict[str, TopicInfo] = {}
        for conn in self._connections:
            msgdef = conn.msgdef
            text = msgdef.data if msgdef.format != MessageDefinitionFormat.NONE else ""
            info = infos.get(conn.topic)
            if info is None:
                infos[conn.topic] = TopicInfo(
                    topic=conn.topic, msgtype=conn.msgtype, encoding=self._encoding(conn),
                    msgdef=text or "",
                    msgdef_format="idl" if msgdef.format == MessageDefinitionFormat.IDL
                    else "msg",
                    count=int(conn.msgcount or 0),
                )
            else:
                info.count = (info.count or 0) + int(conn.msgcount or 0)
        return sorted(infos.values(), key=lambda t: t.topic)

    def scan(self, progress: ProgressFn | None = None) -> list[TopicInfo]:
        """Topics with counts and log times from a full pass."""
        infos = {t.topic: t for t in self.topics()}
        return scanned_topics(self.batches(set(infos), progress), lambda: infos)

    def batches(self, topics: set[str], progress: ProgressFn | None = None
                ) -> Iterator[RawBatch]:
        """Messages of ``topics`` in log-time order, at most 8192 per batch."""
        conns = [c for c in self._connections if c.topic in topics]
        total = sum(int(c.msgcount or 0) for c in conns)
        logs: dict[str, list[int]] = {}
        data: dict[str, list[bytes]] = {}
        done = 0
        first: int | None = None
        last: int | None = None

        def flush(topic: str) -> RawBatch:
            return RawBatch(topic, np.asarray(logs.pop(topic), dtype=np.int64),
                            data.pop(topic))

        if not conns:
            return
        with self._reader:
            it = self._reader.messages(connections=conns)
            while True:
                try:
                    item = next(it)
                except StopIteration:
                    break
                except (sqlite3.DatabaseError, Exception) as err:
                    self._broken(err, first, last)
                    break
                conn, stamp, raw = item
                if first is None:
                    first = int(stamp)
                logs.setdefault(conn.topic, []).append(int(stamp))
                data.setdefault(conn.topic, []).append(bytes(raw))
                last = int(stamp)
                done += 1
                if len(logs[conn.topic]) >= _BATCH:
                    if progress is not None:
                        progress(done, total)
                    yield flush(conn.topic)
        for topic in list(logs):
            yield flush(topic)
        if progress is not None:
            progress(done, total)
        if done < total and not self.report.lost:
            self.report.warnings.append(
                f"{self.log.path}: the index/metadata announces {total} messages on "
                f"{', '.join(sorted(topics & {c.topic for c in conns}))} but only {done} "
                "could be read; the metadata does not match the storage (e.g. a QoS mismatch "
                "in metadata.yaml): run `ros2 bag reindex` on a copy")

    def _broken(self, err: Exception, first: int | None, last: int | None) -> None:
        if last is None:
            raise UnreadableLogError(
                f"{self.log.path}: no message could be read ({brief(err)}); "
                "the storage file is damaged or truncated", path=self.log.path) from err
        t = ns_to_s(last)
        t0 = ns_to_s(first) if first is not None else t
        self.report.salvaged.append(TimeRange(t0, t, (), "read before the damage"))
        self.report.lost.append(TimeRange(t, float("inf"), (),
                                          f"storage damaged: {brief(err)}"))
        self.report.warnings.append(
            f"{self.log.path}: storage damaged after log time {t:.3f} s "
            f"({brief(err)}); later messages are lost")
