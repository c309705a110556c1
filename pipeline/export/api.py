"""``export_mcap``: a log plus its estimate -> one MCAP for Foxglove, PlotJuggler or ROS 2.

In: a log path (MCAP, ROS 1 bag, ROS 2 bag directory), the springs and payload to estimate
with, an output path. Out: the MCAP (:mod:`pipeline.export.write`) holding every topic of the
log as CDR (:mod:`pipeline.export.raw`) and the estimate topics
(:mod:`pipeline.export.topics`), each estimate message at the log time of its joint-state
message (:mod:`pipeline.export.clock`); an :class:`ExportResult` summarising it.
The output is checked before any work and never replaces an input or a non-MCAP file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline import __version__
from pipeline.estimate import Estimate, estimate
from pipeline.export.clock import cdr_header_stamps, sample_log_times
from pipeline.export.raw import RawLog, read_raw
from pipeline.export.topics import estimate_topics
from pipeline.export.write import EXPORT, write_mcap
from pipeline.fileio.outputs import check_output_file
from pipeline.ingest import Telemetry, TopicMapping, ingest
from pipeline.ingest.readers.base import ProgressFn
from pipeline.robot.model import Robot, default_robot
from pipeline.statics.springs import Springs


@dataclass
class ExportResult:
    """path: the MCAP written. raw_topics / estimate_topics: topic names. messages: total
    messages. samples: joint-state samples estimated. warnings: the log's and the export's."""

    path: Path
    raw_topics: list[str]
    estimate_topics: list[str]
    messages: int
    samples: int
    warnings: list[str] = field(default_factory=list)


def sample_times(tel: Telemetry, raw: RawLog) -> np.ndarray:
    """(N,) int64 log time of each telemetry sample, from the raw joint-state topic."""
    js = raw.topic(tel.metadata.topics.get("joint_states", ""))
    if js is None:
        return tel.stamp_ns.astype(np.int64).copy()
    return sample_log_times(tel.stamp_ns, cdr_header_stamps(js.payloads), js.log_time_ns)


def export_estimate(tel: Telemetry, est: Estimate, raw: RawLog, out: Path, *,
                    springs_source: str = "") -> ExportResult:
    """Write ``raw``'s topics and ``est``'s into ``out`` (already checked)."""
    log_ns = sample_times(tel, raw)
    mine = estimate_topics(est, tel.stamp_ns, log_ns)
    names = {t.topic for t in mine}
    kept = [t for t in raw.topics if t.topic not in names]
    warnings = [*est.warnings, *raw.warnings]
    if len(kept) < len(raw.topics):  # the log is itself an export: its estimate is replaced
        warnings.append(f"{tel.metadata.source}: the log already holds swaylab estimate topics "
                        f"({len(raw.topics) - len(kept)}); they are replaced by this estimate")
    topics = [*kept, *mine]
    meta = {"swaylab": {
        "swaylab_version": __version__, "source_log": Path(tel.metadata.source).name,
        "springs_source": springs_source or est.springs_source,
        "payload_kg": f"{est.payload_kg:g}",
        "estimate_topics": json.dumps([t.topic for t in mine]),
        "time_base": "estimate messages: header stamp = joint-state stamp, log time = that "
                     "joint-state message's log time"}}
    write_mcap(out, topics, schema_encoding=raw.schema_encoding, metadata=meta)
    return ExportResult(out, [t.topic for t in kept], [t.topic for t in mine],
                        sum(len(t.payloads) for t in topics), len(est), warnings)


def export_mcap(log: str | Path, out: str | Path, *, mapping: TopicMapping | None = None,
                springs: Springs | None = None,
                springs_source: str = "", payload_kg: float = 0.0, overwrite: bool = False,
                robot: Robot | None = None, progress: ProgressFn | None = None
                ) -> ExportResult:
    """Ingest (with ``mapping``) and estimate ``log``, then write it with its estimate to
    ``out`` (an MCAP); the mapping's ``.msg`` files also serve to re-encode ROS 1 topics.

    Raises:
        OutputError: ``out`` exists (without ``overwrite``), is an input, or is not an MCAP.
        IngestError / EstimateError subclasses: the log cannot be read or estimated.
        ExportWriteError: the MCAP cannot be written.
    """
    target = check_output_file(out, kind="mcap", what=EXPORT, overwrite=overwrite,
                               inputs=[log, *(mapping.msg_paths() if mapping else [])])
    mapping = mapping or TopicMapping()
    tel = ingest(log, mapping, progress=progress)
    est = estimate(tel, robot or default_robot(), springs=springs, payload_kg=payload_kg)
    raw = read_raw(log, msg_files=mapping.msg_files)
    return export_estimate(tel, est, raw, target, springs_source=springs_source)
