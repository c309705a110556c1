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
A topic without any usable definition is left out with a warning. Memory: the whole log is
held (about its uncompressed size).
"""

from __future__ import annotations

from collections.abc import Callable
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


def read_raw(path: str | Path, progress: ProgressFn | None = None, *,
             msg_files: tuple[tuple[str, Path], ...] = ()) -> RawLog:
    """Every message of the log at ``path`` as CDR (see the module docstring); ``msg_files``
    ((type, .msg path) pairs, as in a topic mapping) define types the log does not embed.

    Raises:
        IngestError subclasses: the log cannot be opened (as ``swaylab ingest`` would say).
    """
    p = Path(path)
    source = open_source(detect(p))
    infos = {t.topic: t for t in source.topics()}
    out = RawLog(topics=[], warnings=list(source.report.warnings))
    schemas: dict[str, tuple[str, str, Callable[[bytes], bytes] | None]] = {}
    for name, info in sorted(infos.items()):
        if info.encoding not in ("cdr", "ros1"):
            out.warnings.append(f"{p}: topic {name}: encoding {info.encoding!r} is not ROS; "
                                "left out of the export")
            continue
        try:
            schemas[name] = _schema(info, p, msg_files, out.warnings)
        except (SwaylabError, ValueError, KeyError) as err:
            out.warnings.append(f"{p}: topic {name}: no usable message definition ({err}); "
                                "left out of the export")
    times: dict[str, list[np.ndarray]] = {n: [] for n in schemas}
    payloads: dict[str, list[bytes]] = {n: [] for n in schemas}
    dropped: dict[str, int] = {}
    for batch in source.batches(set(schemas), progress):
        conv = schemas[batch.topic][2]
        times[batch.topic].append(batch.log_time_ns)
        if conv is None:
            payloads[batch.topic].extend(batch.payloads)
            continue
        kept = []
        for k, raw in enumerate(batch.payloads):
            try:
                payloads[batch.topic].append(conv(raw))
                kept.append(k)
            except Exception:  # rosbags raises assorted errors on malformed bytes
                dropped[batch.topic] = dropped.get(batch.topic, 0) + 1
        times[batch.topic][-1] = batch.log_time_ns[kept]
    for name, n in dropped.items():
        out.warnings.append(f"{p}: topic {name}: {n} message(s) do not match their ROS 1 "
                            "definition (damaged); left out of the export")
    for name, (text, schema_encoding, _conv) in schemas.items():
        log = (np.concatenate(times[name]).astype(np.int64) if times[name]
               else np.zeros(0, dtype=np.int64))
        out.topics.append(OutTopic(name, infos[name].msgtype, text, "", log, payloads[name]))
        out.schema_encoding[name] = schema_encoding
        out.source_encoding[name] = infos[name].encoding
    return out
