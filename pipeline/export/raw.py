"""The log's own messages, ready to copy into the export: every topic as ROS 2 CDR.

In: a log path (MCAP, ROS 1 bag, ROS 2 bag directory), read with ingest's readers
(:func:`pipeline.ingest.readers.open_source`, the same salvage rules as ``swaylab ingest``).
Out: one :class:`~pipeline.logio.serialize.OutTopic` per topic with its recorder log times and
serialised messages, plus warnings for topics left out.

CDR topics are copied byte for byte with the definition the log embeds (``ros2msg`` or
``ros2idl``; generated from rosbags' ROS 2 Humble types when the log embeds none). ROS 1 topics
are converted to the ROS 2 type of the same name with rosbags' bag converter
(``rosbags.convert.converter.generate_message_converter``: byte-level ``ros1_to_cdr`` when the
wire formats agree, field migration otherwise, e.g. ``std_msgs/Header`` loses ``seq``), so the
export holds standard ROS 2 Humble types; a type Humble lacks keeps the log's definition.
A topic without any usable definition is left out with a warning. Memory: :class:`RawReader`
holds one batch at a time; :func:`read_raw` the whole log (about its uncompressed size).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.convert.converter import generate_message_converter
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.base import Nodetype
from rosbags.typesys.store import Typestore

from pipeline.errors import SwaylabError
from pipeline.ingest.decode import build_typestore
from pipeline.ingest.formats import detect
from pipeline.ingest.readers import TopicInfo, open_source
from pipeline.ingest.readers.base import ProgressFn
from pipeline.logio.serialize import OutTopic, typestore_for


@dataclass
class RawLog:
    """topics: the log's topics as CDR (sorted by topic name); schema_encoding: topic ->
    ``ros2msg`` or ``ros2idl``; encoding: topic -> the encoding in the log (``cdr``/``ros1``);
    warnings: topics left out and why."""

    topics: list[OutTopic]
    schema_encoding: dict[str, str] = field(default_factory=dict)
    source_encoding: dict[str, str] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def topic(self, name: str) -> OutTopic | None:
        """The topic called ``name``, or None."""
        return next((t for t in self.topics if t.topic == name), None)


def _ros2_store_for(ros1: Typestore, msgtype: str) -> Typestore:
    """ROS 2 Humble's typestore, plus the log's own types that Humble lacks (a fresh store
    when any is added: the shared one is never changed)."""
    humble = typestore_for("cdr")
    missing = {name: ros1.fielddefs[name] for name in _closure(ros1, msgtype)
               if name not in humble.types}
    if not missing:
        return humble
    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register(missing)
    return store


def _closure(store: Typestore, msgtype: str) -> list[str]:
    """``msgtype`` and every type it nests, from ``store``'s field definitions."""
    seen: list[str] = []
    todo = [msgtype]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.append(name)
        for _field, desc in store.fielddefs[name][1]:
            sub = desc[1][0] if desc[0] in (Nodetype.SEQUENCE, Nodetype.ARRAY) else desc
            if sub[0] == Nodetype.NAME:
                todo.append(str(sub[1]))
    return seen


def _schema(info: TopicInfo, path: Path, msg_files: tuple[tuple[str, Path], ...],
            warnings: list[str]) -> tuple[str, str, Callable[[bytes], bytes] | None]:
    """(definition text, schema encoding, converter or None) for one topic."""
    store = build_typestore(info, msg_files, path, warnings)
    if info.encoding == "ros1":
        dst = _ros2_store_for(store, info.msgtype)
        convert = generate_message_converter(store, dst, info.msgtype, info.msgtype, {},
                                             src_is2=False, dst_is2=True)
        text, _ = dst.generate_msgdef(info.msgtype, ros_version=2)
        return text, "ros2msg", lambda raw: bytes(convert(raw))
    if info.msgdef.strip():
        return info.msgdef, "ros2idl" if info.msgdef_format == "idl" else "ros2msg", None
    text, _ = store.generate_msgdef(info.msgtype, ros_version=2)
    return text, "ros2msg", None


class RawReader:
    """The log's topics ready to copy, read batch by batch (:meth:`batches`) in bounded
    memory. ``topics``: the copyable topic names, sorted; ``msgtype``, ``msgdef``,
    ``schema_encoding``, ``source_encoding``: per topic; ``warnings``: topics left out, and
    (after a pass) messages dropped."""

    def __init__(self, path: str | Path, msg_files: tuple[tuple[str, Path], ...] = ()) -> None:
        self.path = p = Path(path)
        self.source = open_source(detect(p))
        infos = {t.topic: t for t in self.source.topics()}
        self.warnings: list[str] = list(self.source.report.warnings)
        self._schemas: dict[str, tuple[str, str, Callable[[bytes], bytes] | None]] = {}
        for name, info in sorted(infos.items()):
            if info.encoding not in ("cdr", "ros1"):
                self.warnings.append(f"{p}: topic {name}: encoding {info.encoding!r} is not "
                                     "ROS; left out of the export")
                continue
            try:
                self._schemas[name] = _schema(info, p, msg_files, self.warnings)
            except (SwaylabError, ValueError, KeyError) as err:
                self.warnings.append(f"{p}: topic {name}: no usable message definition ({err});"
                                     " left out of the export")
        self.topics = list(self._schemas)
        self.msgtype = {n: infos[n].msgtype for n in self.topics}
        self.msgdef = {n: self._schemas[n][0] for n in self.topics}
        self.schema_encoding = {n: self._schemas[n][1] for n in self.topics}
        self.source_encoding = {n: infos[n].encoding for n in self.topics}
        self.dropped: dict[str, int] = {}

    def batches(self, topics: set[str] | None = None, progress: ProgressFn | None = None
                ) -> Iterator[tuple[str, np.ndarray, list[bytes]]]:
        """(topic, (K,) int64 log times, K CDR payloads) of ``topics`` (default all), in file
        order; ROS 1 messages converted (a damaged one is dropped and counted in
        ``dropped``)."""
        want = set(self.topics) if topics is None else set(topics) & set(self.topics)
        for batch in self.source.batches(want, progress):
            conv = self._schemas[batch.topic][2]
            if conv is None:
                yield batch.topic, batch.log_time_ns, list(batch.payloads)
                continue
            kept, out = [], []
            for k, raw in enumerate(batch.payloads):
                try:
                    out.append(conv(raw))
                    kept.append(k)
                except Exception:  # rosbags raises assorted errors on malformed bytes
                    self.dropped[batch.topic] = self.dropped.get(batch.topic, 0) + 1
            yield batch.topic, batch.log_time_ns[kept], out

    def dropped_warnings(self) -> list[str]:
        """One warning per topic with dropped messages."""
        return [f"{self.path}: topic {name}: {n} message(s) do not match their ROS 1 "
                "definition (damaged); left out of the export" for name, n in self.dropped.items()]


def read_raw(path: str | Path, progress: ProgressFn | None = None, *,
             msg_files: tuple[tuple[str, Path], ...] = ()) -> RawLog:
    """Every message of the log at ``path`` as CDR, in memory (see the module docstring;
    :class:`RawReader` reads them batch by batch); ``msg_files`` ((type, .msg path) pairs, as
    in a topic mapping) define types the log does not embed.

    Raises:
        IngestError subclasses: the log cannot be opened (as ``swaylab ingest`` would say).
    """
    reader = RawReader(path, msg_files)
    times: dict[str, list[np.ndarray]] = {n: [] for n in reader.topics}
    payloads: dict[str, list[bytes]] = {n: [] for n in reader.topics}
    for topic, log_ns, data in reader.batches(None, progress):
        times[topic].append(log_ns)
        payloads[topic].extend(data)
    out = RawLog(topics=[], warnings=[*reader.warnings, *reader.dropped_warnings()])
    for name in reader.topics:
        log = (np.concatenate(times[name]).astype(np.int64) if times[name]
               else np.zeros(0, dtype=np.int64))
        out.topics.append(OutTopic(name, reader.msgtype[name], reader.msgdef[name], "", log,
                                   payloads[name]))
        out.schema_encoding[name] = reader.schema_encoding[name]
        out.source_encoding[name] = reader.source_encoding[name]
    return out
