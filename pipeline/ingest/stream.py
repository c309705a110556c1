"""Bounded-memory ingest straight to a file: a log -> Parquet or CSV, window by window.

In: a log (as :func:`pipeline.ingest.ingest`), an output path ending in ``.parquet`` or ``.csv``,
the mapping, the joint order and a window length (s of recorder time). Out: the same table as
:func:`pipeline.ingest.export.write_telemetry` (Parquet: a row group per window — consecutive
windows share one beyond :data:`MAX_ROW_GROUPS` — metadata and Range series in the footer; CSV:
appended chunk by chunk, plus ``OUT.csv.meta.json``) and the :class:`IngestMetadata`,
accumulated over the windows. ``.npz`` cannot be appended (a zip of whole arrays): it goes
through the in-memory path, as does any log up to ``in_memory_max_bytes`` on disk (the command
line's :data:`IN_MEMORY_LOG_BYTES`: exact, and faster than windows). Written to a temporary
file beside the target and renamed at the end: on any error (also the whole-log checks: no
JointState, a joint never logged, degrees) nothing is left. Memory: the values of about one
window, plus 24-32 B per message (twice that while growing) for the whole-log statistics
(stamps, lags, clock model, rates and gaps).

How (:mod:`pipeline.ingest.windows`): the log is read once. Per topic, decoded messages are
repaired as they arrive (clock jumps, out-of-order counts; :mod:`pipeline.ingest.align`); a
header stamp is released once the recorder time read passes it by the median lag + 1 s (the
clock-jump bound: no later message can carry an earlier repaired stamp) + ``EDGE_MARGIN_NS``.
Released stamps are sorted, de-duplicated and merged like the whole log. Joint rows are written
once every column's next finite value is known (NaN interpolated between the same two samples
as in the whole log) and the IMU has two samples, one after them (slerp on the same interval,
same time origin).

Exactness against ``ingest()`` (tests: 1e-12, out-of-order, duplicate, partial and jumped
stamps, NaN runs and invalid IMU samples across window edges; metadata equal). Deviations:
- an applied IMU clock model (> 5 ms) is the fit to the stamps read so far, re-fitted whenever
  their number doubles (the metadata holds the whole-log fit): IMU columns then differ by the
  model change times the signal rate (13.7 ms + 40 ppm test: < 1.2e-4, joint columns exact);
- the clock-jump median lag and the IMU end-hold tolerance (half the median IMU period) are
  those of the messages read so far (identical for a steady recorder latency);
- a message more than ``EDGE_MARGIN_NS`` behind later ones in file order is dropped (warned);
- a column NaN for longer than ``HOLD_BYTES`` of rows is written holding its last value
  (velocity/effort not logged yet: NaN, warned), and a joint position with no finite value in
  that span raises :class:`MissingJointError`; the degrees check fails at the first window.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.fileio.outputs import atomic_file
from pipeline.ingest.api import (
    describe_mapping,
    ingest,
    range_series,
    report_filled_joints,
    stamp_report,
    unreadable,
)
from pipeline.ingest.collect import BatchDecoder
from pipeline.ingest.errors import (
    EmptyLogError,
    IngestError,
    WindowError,
    read_errors,
)
from pipeline.ingest.export import (
    WORK_PARQUET_OPTIONS,
    ChunkWriter,
    series_dict,
    sidecar_text,
    write_telemetry,
)
from pipeline.ingest.fastpath import JointBatch
from pipeline.ingest.formats import detect
from pipeline.ingest.mapping import TopicMapping
from pipeline.ingest.outputs import check_outputs, csv_identity
from pipeline.ingest.readers import open_source
from pipeline.ingest.readers.base import LogSource, ProgressFn
from pipeline.ingest.telemetry import IngestMetadata
from pipeline.ingest.windows import EDGE_MARGIN_NS, RowStreamer
from pipeline.robot.names import default_joint_names

MAX_ROW_GROUPS = 128
"""Parquet row groups at most (when the log indexes its message count): consecutive windows
share a row group beyond that, since the writer holds ~2 KB per column and row group."""


@dataclass
class StreamResult:
    """What :func:`stream_to_file` wrote: metadata, rows (joint-state samples), files."""

    metadata: IngestMetadata
    rows: int
    files: list[Path] = field(default_factory=list)


def _decoded(source: LogSource, dec: BatchDecoder, p: Path, fmt: str,
             progress: ProgressFn | None) -> Iterator[tuple[str, Any]]:
    """(role, decoded part) in file order; reader damage -> :class:`UnreadableLogError`."""
    it = iter(source.batches(dec.topics(), progress))
    while True:
        try:
            batch = next(it)
            yield dec.decode(batch)
        except StopIteration:
            return
        except IngestError:
            raise
        except read_errors() as err:
            raise unreadable(p, fmt, err) from err


def _stream(p: Path, mapping: TopicMapping, names: tuple[str, ...], window_s: float,
            progress: ProgressFn | None, fast: bool, sink: ChunkWriter
            ) -> tuple[IngestMetadata, str, int]:
    """Read, align and write the whole log; (metadata, Range series JSON, rows written)."""
    log = detect(p)
    warnings: list[str] = []
    try:
        source = open_source(log)
        dec = BatchDecoder(source, {t.topic: t for t in source.topics()}, mapping, names, p,
                           warnings, fast=fast)
    except IngestError:
        raise
    except read_errors() as err:
        raise unreadable(p, log.fmt, err) from err
    sink.min_rows = -(-(dec.js_info.count or 0) // MAX_ROW_GROUPS)
    roles = dec.mapping.topics()
    meta = IngestMetadata(source=str(p), format=source.fmt, topics=roles, joint_names=names)
    describe_mapping(meta, mapping, dec.mapping, names)
    js_topic, imu_topic = roles["joint_states"], roles.get("imu")
    st = RowStreamer(p, js_topic, names, imu_topic in dec.decoders, sink, meta)
    st.robot_source = mapping.robot_source
    step = max(int(window_s * 1e9), 1)
    ends: dict[str, int] = {}
    imu_fast = imu_bad = 0
    for role, part in _decoded(source, dec, p, log.fmt, progress):
        if isinstance(part, JointBatch):
            st.feed_joints(part)
            topic = st.js
        elif part is not None and st.imu is not None:
            imu_fast, imu_bad = imu_fast + part.fast, imu_bad + part.malformed
            st.imu.add(part.stamp_ns, part.log_ns, part.values)
            topic = st.imu
        else:
            continue
        if topic.last_log is None:
            continue
        if role not in ends:
            ends[role] = int(topic.raw_log.view().min()) + step
        while ends[role] <= topic.last_log:
            st.advance(role, ends[role])
            ends[role] += step
    meta.lost, meta.salvaged = list(source.report.lost), list(source.report.salvaged)
    warnings[:0] = source.report.warnings
    if st.js.raw_stamp.n == 0:
        why = "; ".join(warnings[:2]) or "the topic holds no message"
        raise EmptyLogError(f"{p}: topic {js_topic} has no decodable JointState message ({why}); "
                            "check the log with `swaylab inspect`", path=p, topic=js_topic)
    st.advance("imu", None)
    st.advance("joint_states", None)
    meta.fast_decoded = st.fast + imu_fast
    meta.dropped = dict(dec.dropped)
    if st.malformed:
        meta.dropped[js_topic] = st.malformed
    if imu_bad and imu_topic is not None:
        meta.dropped[imu_topic] = imu_bad
    _joint_meta(st, meta, warnings)
    _imu_meta(st, imu_topic, meta, warnings)
    corners = range_series(p, roles.get("corner_heights"), dec.ranges.get("corner_heights"),
                      "corner", meta, warnings)
    tires = range_series(p, roles.get("tire_compression"), dec.ranges.get("tire_compression"),
                    "tire", meta, warnings)
    meta.warnings = warnings
    return meta, json.dumps(series_dict(corners, tires), sort_keys=True), st.rows


def _joint_meta(st: RowStreamer, meta: IngestMetadata, warnings: list[str]) -> None:
    """The joint-state part of the metadata, in the order of ``api._assemble``."""
    p, topic, nj = st.p, st.js_topic, st.nj
    stamp_report(meta, topic, st.js.report(), st.js.raw_stamp.n, warnings, p)
    if st.js.partial:
        meta.merged_partial[topic] = st.js.partial
        warnings.append(f"{p}: {topic}: {st.js.partial} messages with disjoint joint sets "
                        "shared a stamp with another (one publisher per leg?); merged into one "
                        "sample")
    if st.extra:
        warnings.append(f"{p}: {topic}: ignored {len(st.extra)} names that are not "
                        f"robot joints: {', '.join(sorted(st.extra)[:6])}")
    report_filled_joints(meta, warnings, p, topic, st.names, st.missing, st.nan_before,
                         st.nan_before)
    for k, what in ((1, "velocity"), (2, "effort")):
        if not st.seen[k * nj: (k + 1) * nj].any():
            warnings.append(f"{p}: {topic}: no {what} values in the log; {what} is NaN")
        elif st.filled[k]:
            warnings.append(f"{p}: {topic}: missing/NaN {what} values interpolated")
    late = [c for c in np.flatnonzero(st.absent & st.seen).tolist()]
    if late:
        warnings.append(f"{p}: {topic}: {len(late)} velocity/effort column(s) first logged "
                        f"after {st.cap} samples; the earlier rows stay NaN (streamed export)")
    if st.js.late:
        meta.dropped[topic] = meta.dropped.get(topic, 0) + st.js.late
        warnings.append(f"{p}: {topic}: {st.js.late} messages logged over "
                        f"{EDGE_MARGIN_NS * 1e-9:g} s after later ones; dropped (streamed)")
    stamps = st.js.released.view()
    meta.time_span_s = (float(stamps[0] * 1e-9), float(stamps[-1] * 1e-9))
    meta.duration_s = float(stamps[-1] * 1e-9 - stamps[0] * 1e-9)


def _imu_meta(st: RowStreamer, topic: str | None, meta: IngestMetadata,
              warnings: list[str]) -> None:
    """The IMU part of the metadata, in the order of ``api._imu``."""
    imu, p = st.imu, st.p
    if imu is None or topic is None or imu.raw_stamp.n == 0 or st.model is None:
        return
    stamp_report(meta, topic, imu.report(), imu.raw_stamp.n, warnings, p)
    model = st.model
    meta.imu_clock_offset_s = model.offset_ns * 1e-9
    meta.imu_clock_drift_ppm = model.drift * 1e6
    if st.applied:
        meta.imu_clock_offset_applied = True
        ahead, ppm = -model.offset_ns * 1e-9, -model.drift * 1e6
        warnings.append(f"{p}: {topic}: IMU clock runs {ahead:+.4f} s ahead of the joint clock, "
                        f"drifting {ppm:+.1f} ppm (estimated from recorder times); IMU stamps "
                        "mapped onto the joint clock")
    if st.imu_dropped:
        meta.dropped[topic] = meta.dropped.get(topic, 0) + st.imu_dropped
        warnings.append(f"{p}: {topic}: {st.imu_dropped} samples with invalid quaternion "
                        "dropped")
    meta.imu_samples_outside = st.outside
    if st.outside:
        warnings.append(f"{p}: {topic}: {st.outside} joint samples outside the IMU's time span "
                        "have NaN attitude/gyro/accel")
    if imu.late:
        meta.dropped[topic] = meta.dropped.get(topic, 0) + imu.late
        warnings.append(f"{p}: {topic}: {imu.late} messages logged over "
                        f"{EDGE_MARGIN_NS * 1e-9:g} s after later ones; dropped (streamed)")


def ingest_to_file(path: str | Path, out_path: str | Path, mapping: TopicMapping | None = None,
                   *, joint_names: Sequence[str] | None = None, window_s: float = 30.0,
                   progress: ProgressFn | None = None, overwrite: bool = False,
                   fast: bool = True) -> IngestMetadata:
    """Ingest the log at ``path`` straight into ``out_path`` (.parquet, .csv; .npz in memory).

    Args:
        path, mapping, joint_names, progress, fast: as :func:`pipeline.ingest.ingest`.
        out_path: the output; its extension picks the format (module docstring).
        window_s: recorder time per window, s (> 0): one Parquet row group / CSV chunk each.
        overwrite: replace an existing output.

    Returns the metadata (as ``ingest(path).metadata``; see the module docstring).
    Raises: the IngestError subclasses of ``ingest``; ExportError for the output.
    """
    return stream_to_file(path, out_path, mapping, joint_names=joint_names, window_s=window_s,
                          progress=progress, overwrite=overwrite, fast=fast).metadata


IN_MEMORY_LOG_BYTES = 128 * 1024 * 1024
"""Logs whose storage files total at most this are aligned in memory by the command line
(exact, and faster than windows): about 20 minutes of 36-joint 100 Hz joint states plus IMU,
some 0.6 GB peak memory. Larger logs are streamed window by window."""

MIN_WINDOW_S = 0.1
"""Shortest streaming window, s (each window costs a pass over the buffered stamps)."""


def storage_bytes(path: str | Path) -> int:
    """Total size of the log's storage files, bytes (the log's format is detected)."""
    return sum(f.stat().st_size for f in detect(Path(path)).files)


def stream_to_file(path: str | Path, out_path: str | Path, mapping: TopicMapping | None = None,
                   *, joint_names: Sequence[str] | None = None, window_s: float = 30.0,
                   progress: ProgressFn | None = None, overwrite: bool = False,
                   fast: bool = True, in_memory_max_bytes: int = 0,
                   work_file: bool = False) -> StreamResult:
    """:func:`ingest_to_file`, returning also the row count and the files written.

    ``work_file``: the Parquet file is a work file, read back once and removed (a windowed
    estimate's): written uncompressed (:data:`~pipeline.ingest.export.WORK_PARQUET_OPTIONS`).

    ``in_memory_max_bytes``: a log whose storage is at most this many bytes is aligned in
    memory (:func:`pipeline.ingest.ingest`) and written whole, as NPZ always is (0: always
    stream Parquet and CSV; the command line passes :data:`IN_MEMORY_LOG_BYTES`).
    """
    out = Path(out_path)
    ext = out.suffix.lower()
    inputs = [Path(path), *(mapping.msg_paths() if mapping is not None else [])]
    files = check_outputs(out, inputs=inputs, overwrite=overwrite)  # before any work
    if not (MIN_WINDOW_S <= window_s < float("inf")):
        raise WindowError(f"window_s {window_s:g}: give the window in seconds, at least "
                          f"{MIN_WINDOW_S:g} and finite")
    if ext == ".npz" or (in_memory_max_bytes and storage_bytes(path) <= in_memory_max_bytes):
        tel = ingest(path, mapping, joint_names=joint_names, progress=progress, fast=fast)
        files = write_telemetry(tel, out, overwrite=overwrite, inputs=inputs)
        return StreamResult(tel.metadata, len(tel), files)
    names = tuple(joint_names) if joint_names is not None else default_joint_names()
    with contextlib.ExitStack() as stack:  # the CSV sidecar is renamed after the table
        side = stack.enter_context(atomic_file(files[1])) if ext == ".csv" else None
        tmp = stack.enter_context(atomic_file(out))
        sink = ChunkWriter(tmp, ext, options=WORK_PARQUET_OPTIONS if work_file else None)
        try:
            meta, ranges_json, rows = _stream(Path(path), mapping or TopicMapping(), names,
                                              window_s, progress, fast, sink)
        except BaseException:
            sink.abort()
            raise
        meta_json = json.dumps(meta.to_dict(), sort_keys=True)
        sink.close(meta_json, ranges_json)
        if side is not None:
            side.write_text(sidecar_text(meta_json, ranges_json, csv_identity(tmp, out.name)),
                            encoding="utf-8")
    return StreamResult(meta, rows, files)

