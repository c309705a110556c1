"""``export_mcap``: a log plus its estimate -> one MCAP for Foxglove, PlotJuggler or ROS 2.

In: a log path (MCAP, ROS 1 bag, ROS 2 bag directory), the springs and payload to estimate
with, an output path. Out: the MCAP (:mod:`pipeline.export.write`) holding every topic of the
log as CDR (:mod:`pipeline.export.raw`) and the estimate topics
(:mod:`pipeline.export.topics`), each estimate message at the log time of its joint-state
message (:mod:`pipeline.export.clock`); an :class:`ExportResult` summarising it. The log is
estimated as every command estimates it (:func:`pipeline.estimate.estimate_log`) and the MCAP
is written block by block of samples (bounded memory; ``export_estimate`` does it in memory
for an Estimate at hand).
The output is checked before any work and never replaces an input or a non-MCAP file.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from pipeline import __version__
from pipeline.estimate import WINDOW_S, Estimate, estimate_log, open_log
from pipeline.estimate.sources import TelemetryRows, read_rows
from pipeline.export.clock import cdr_header_stamps, sample_log_times
from pipeline.export.raw import RawLog, RawReader
from pipeline.export.topics import estimate_topics, moves_topic
from pipeline.export.write import EXPORT, Block, write_mcap, write_mcap_blocks
from pipeline.fileio.outputs import check_output_file
from pipeline.ingest import Telemetry, TopicMapping
from pipeline.ingest.readers.base import ProgressFn
from pipeline.logio.serialize import OutTopic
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
        "robot": json.dumps(est.robot, sort_keys=True),
        "estimate_topics": json.dumps([t.topic for t in mine]),
        "time_base": "estimate messages: header stamp = joint-state stamp, log time = that "
                     "joint-state message's log time"}}
    write_mcap(out, topics, schema_encoding=raw.schema_encoding, metadata=meta)
    return ExportResult(out, [t.topic for t in kept], [t.topic for t in mine],
                        sum(len(t.payloads) for t in topics), len(est), warnings)


def export_mcap(log: str | Path, out: str | Path, *, mapping: TopicMapping | None = None,
                springs: Springs | None = None,
                springs_source: str = "", payload_kg: float = 0.0, overwrite: bool = False,
                robot: Robot | None = None, progress: ProgressFn | None = None,
                window_s: float = WINDOW_S) -> ExportResult:
    """Estimate ``log`` (:func:`pipeline.estimate.estimate_log`, windows of ``window_s``, as
    every command) and write it with its estimate to ``out`` (an MCAP), streamed: the log's
    messages and the estimate's are written :data:`BLOCK_SAMPLES` joint-state samples at a
    time, so memory stays bounded whatever the log's length. The mapping's ``.msg`` files
    also serve to re-encode ROS 1 topics.

    Raises:
        OutputError: ``out`` exists (without ``overwrite``), is an input, or is not an MCAP.
        IngestError / EstimateError subclasses: the log cannot be read or estimated.
        ExportWriteError: the MCAP cannot be written.
    """
    target = check_output_file(out, kind="mcap", what=EXPORT, overwrite=overwrite,
                               inputs=[log, *(mapping.msg_paths() if mapping else [])])
    mapping = mapping or TopicMapping()
    robot = robot or default_robot()
    work = Path(tempfile.mkdtemp(prefix="swaylab-export-"))
    try:
        src = open_log(log, work, robot, mapping, progress)
        est = estimate_log(src, robot, work_dir=work / "arrays", springs=springs,
                           springs_source=springs_source or None, payload_kg=payload_kg,
                           window_s=window_s)
        raw = RawReader(log, mapping.msg_files)
        log_ns = _sample_log_times(src, raw)
        return _write_streamed(target, src, est, work / "arrays", raw, log_ns, springs_source)
    finally:
        shutil.rmtree(work, ignore_errors=True)


BLOCK_SAMPLES = 3000
"""Joint-state samples per block of the streamed export (30 s at 100 Hz: some 15 MB of
estimate messages)."""
BLOCK_ARRAYS = ("t", "base_pose", "forces", "tau", "tau_ratio", "tau_measured",
                "tau_ratio_measured", "max_tau_ratio", "max_tau_ratio_measured", "in_contact")
"""The estimate arrays the topics of a block read (:mod:`pipeline.export.topics`)."""


def _sample_log_times(src: TelemetryRows, raw: RawReader) -> np.ndarray:
    """(N,) int64 log time of each sample, from a pass over the raw joint-state topic."""
    topic = src.metadata.topics.get("joint_states", "")
    stamps: list[np.ndarray] = []
    logs: list[np.ndarray] = []
    for _topic, log_ns, payloads in raw.batches({topic}):
        stamps.append(cdr_header_stamps(payloads))
        logs.append(np.asarray(log_ns, dtype=np.int64))
    stamp_ns = np.asarray(src.stamp_ns, dtype=np.int64)
    if not stamps:
        return stamp_ns.copy()
    return sample_log_times(stamp_ns, np.concatenate(stamps), np.concatenate(logs))


def _write_streamed(target: Path, src: TelemetryRows, est: Estimate, arrays: Path,
                    raw: RawReader, log_ns: np.ndarray, springs_source: str) -> ExportResult:
    """The export MCAP from the raw reader and the estimate's work arrays, block by block."""
    n = len(est)
    first = _block(est, arrays, 0, min(n, BLOCK_SAMPLES))
    mine = [*estimate_topics(first, src.stamp_ns[:len(first)], log_ns[:len(first)],
                             moves=False), moves_topic(est, log_ns)]
    names = [t.topic for t in mine]
    kept = [name for name in raw.topics if name not in names]
    warnings = [*est.warnings, *raw.warnings]
    if len(kept) < len(raw.topics):  # the log is itself an export: its estimate is replaced
        warnings.append(f"{src.metadata.source}: the log already holds swaylab estimate topics "
                        f"({len(raw.topics) - len(kept)}); they are replaced by this estimate")
    channels = [*((name, raw.msgtype[name], raw.msgdef[name]) for name in kept),
                *((t.topic, t.msgtype, t.msgdef) for t in mine)]
    meta = {"swaylab": {
        "swaylab_version": __version__, "source_log": Path(src.metadata.source).name,
        "springs_source": springs_source or est.springs_source,
        "payload_kg": f"{est.payload_kg:g}",
        "robot": json.dumps(est.robot, sort_keys=True),
        "estimate_topics": json.dumps(names),
        "time_base": "estimate messages: header stamp = joint-state stamp, log time = that "
                     "joint-state message's log time"}}
    blocks = _blocks(est, arrays, src.stamp_ns, log_ns, raw, kept, mine[-1])
    total = write_mcap_blocks(target, channels, blocks, schema_encoding=raw.schema_encoding,
                              metadata=meta)
    return ExportResult(target, kept, names, total, n, [*warnings, *raw.dropped_warnings()])


def _block(est: Estimate, arrays: Path, a: int, b: int) -> Estimate:
    """Samples [a, b) of the estimate, read from its work arrays (no moves)."""
    fields: dict[str, Any] = {name: read_rows(arrays / f"{name}.npy", a, b)
                              for name in BLOCK_ARRAYS}
    return replace(est, **fields, moves=(), steps=())


def _blocks(est: Estimate, arrays: Path, stamp_ns: np.ndarray, log_ns: np.ndarray,
            raw: RawReader, kept: list[str], moves: OutTopic) -> Iterator[Block]:
    """The blocks of :func:`~pipeline.export.write.write_mcap_blocks`: per block of samples,
    its estimate messages and the raw and move messages logged up to its last log time; then
    the raw messages logged after the last sample. Channel indices: the ``kept`` raw topics,
    then the estimate's (``/swaylab/moves`` last)."""
    chan = {name: k for k, name in enumerate(kept)}
    n, n_raw = len(est), len(kept)
    moves_channel = -1
    batches = raw.batches(set(kept))
    pending: Block = [(moves_channel, moves.log_time_ns, moves.payloads)]
    last_min = np.iinfo(np.int64).min  # earliest log time of the raw batch read last
    done = False
    for a in range(0, n, BLOCK_SAMPLES):
        b = min(n, a + BLOCK_SAMPLES)
        topics = estimate_topics(_block(est, arrays, a, b), stamp_ns[a:b], log_ns[a:b],
                                 moves=False)
        moves_channel_index = n_raw + len(topics)
        t_hi = int(log_ns[a:b].max())
        while not done and last_min <= t_hi:  # read on until a batch starts after the block
            nxt = next(batches, None)
            if nxt is None:
                done = True
            elif len(nxt[1]):
                pending.append((chan[nxt[0]], np.asarray(nxt[1], dtype=np.int64), nxt[2]))
                last_min = int(np.min(nxt[1]))
        now, pending = _split(pending, t_hi)
        block: Block = [(n_raw + k, t.log_time_ns, t.payloads) for k, t in enumerate(topics)]
        block += [(moves_channel_index if c == moves_channel else c, lt, p) for c, lt, p in now]
        yield block
    rest: Block = [(moves_channel_index if c == moves_channel else c, lt, p)
                   for c, lt, p in pending]
    for topic, log, data in batches:
        rest.append((chan[topic], np.asarray(log, dtype=np.int64), data))
        if sum(len(g[2]) for g in rest) >= BLOCK_SAMPLES:
            yield rest
            rest = []
    yield rest


def _split(groups: Block, t_hi: int) -> tuple[Block, Block]:
    """(the messages logged up to ``t_hi``, the others), group by group."""
    now: Block = []
    later: Block = []
    for c, lt, p in groups:
        early = lt <= t_hi
        if early.all():
            now.append((c, lt, p))
        elif not early.any():
            later.append((c, lt, p))
        else:
            idx = np.flatnonzero(early)
            late = np.flatnonzero(~early)
            now.append((c, lt[idx], [p[i] for i in idx.tolist()]))
            later.append((c, lt[late], [p[i] for i in late.tolist()]))
    return now, later
