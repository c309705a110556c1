"""What a log holds, without decoding it: topics, types, counts, rates, span, gaps, mapping.

In: a log path and a :class:`TopicMapping`. Out: a JSON-ready dict (see :func:`inspect_log`),
from one pass over the log's record headers and log times (messages are not deserialised).
The mapping is resolved as ingest resolves it (:mod:`pipeline.ingest.resolve`), so inspect
shows the topics ingest would read.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pipeline.ingest.align import median
from pipeline.ingest.errors import (
    IngestError,
    MissingTopicError,
    UnreadableLogError,
    brief,
    read_errors,
)
from pipeline.ingest.formats import detect
from pipeline.ingest.mapping import ROLES, TopicMapping, role_type_problem
from pipeline.ingest.readers import open_source
from pipeline.ingest.readers.base import ProgressFn, TopicInfo
from pipeline.ingest.resolve import resolve_topics

GAP_FACTOR = 3.0


def _topic_summary(info: TopicInfo) -> dict[str, Any]:
    logs = np.sort(info.log_times_ns) if info.log_times_ns is not None else np.zeros(0, np.int64)
    out: dict[str, Any] = {"topic": info.topic, "type": info.msgtype, "encoding": info.encoding,
                           "count": int(logs.size), "definition_embedded": bool(info.msgdef),
                           "start_s": None, "end_s": None, "rate_hz": None, "gaps": []}
    if logs.size:
        out["start_s"], out["end_s"] = logs[0] * 1e-9, logs[-1] * 1e-9
    if logs.size > 1:
        dt = np.diff(logs)
        period = float(median(dt))
        out["rate_hz"] = 1e9 / period if period > 0 else None
        big: list[int] = (np.flatnonzero(dt > GAP_FACTOR * period).tolist() if period > 0
                          else [])
        out["gaps"] = [[logs[i] * 1e-9, logs[i + 1] * 1e-9] for i in big[:20]]
        out["gap_count"] = len(big)
    return out


def inspect_log(path: str | Path, mapping: TopicMapping | None = None,
                progress: ProgressFn | None = None) -> dict[str, Any]:
    """Summary of the log at ``path``.

    Returns a dict with ``source``, ``format``, ``topics`` (per topic: type, encoding, count,
    start/end log time s, rate Hz, gaps), ``time_span_s``, ``mapping`` (role -> topic, found,
    type, ``resolved``: taken in place of an absent default topic), ``missing`` (roles whose
    topic is absent), ``notes`` (each resolved role, in words), ``problems`` (damage found
    while reading, a default topic absent with several candidates).
    """
    mapping = mapping or TopicMapping()
    asked = {r: getattr(mapping, r) for r in ROLES}
    log = detect(path)
    try:
        source = open_source(log)
        infos = source.scan(progress)
    except IngestError:
        raise
    except read_errors() as err:
        raise UnreadableLogError(
            f"{path}: the {log.fmt} log could not be read ({brief(err)}); it is "
            "damaged in a way that cannot be salvaged", path=path) from err
    notes: list[str] = []
    ambiguous: list[str] = []
    try:
        mapping, notes = resolve_topics(mapping, {i.topic: i.msgtype for i in infos}, path)
    except MissingTopicError as err:
        ambiguous.append(str(err).removeprefix(f"{path}: "))
    topics = [_topic_summary(i) for i in infos]
    by_name = {t["topic"]: t for t in topics}
    starts = [t["start_s"] for t in topics if t["start_s"] is not None]
    ends = [t["end_s"] for t in topics if t["end_s"] is not None]
    roles = {}
    for role in ROLES:
        topic = getattr(mapping, role)
        found = by_name.get(topic)
        problem = role_type_problem(role, found["type"]) if found else None
        roles[role] = {"topic": topic, "found": found is not None,
                       "type": found["type"] if found else None,
                       "count": found["count"] if found else 0,
                       "type_problem": problem,
                       "resolved": topic != asked.get(role, "")}
    return {
        "source": str(path),
        "format": source.fmt,
        "topics": topics,
        "time_span_s": [min(starts), max(ends)] if starts else None,
        "mapping": roles,
        "missing": [r for r, v in roles.items() if not v["found"]],
        "notes": notes,
        "problems": list(source.report.warnings) + ambiguous + [
            f"topic {v['topic']} cannot be the {r} topic: {v['type_problem']}"
            for r, v in roles.items() if v["type_problem"]],
    }
