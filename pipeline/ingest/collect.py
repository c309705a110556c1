"""Read and decode the mapped topics of an opened log, batch by batch (bounded memory).

In: a :class:`LogSource`, its topics, the :class:`TopicMapping` and the robot's joint names.
Out: :class:`Collected` — concatenated decoded arrays per role, still in file order and
unrepaired (see :mod:`pipeline.ingest.align` for the repair), plus decode counts.
Raw message bytes are dropped after each batch is decoded.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pipeline.ingest.decode import GeneralDecoder, build_typestore, stamp_ns
from pipeline.ingest.errors import MissingTopicError, TopicTypeError
from pipeline.ingest.fastpath import ImuBatch, JointBatch, JointStateDecoder, decode_imu
from pipeline.ingest.mapping import TopicMapping, role_type_problem
from pipeline.ingest.readers.base import LogSource, ProgressFn, RawBatch, TopicInfo
from pipeline.ingest.resolve import resolve_topics


@dataclass
class RangeRaw:
    """Decoded Range messages of one topic: stamp_ns, log_ns (K,) int64, frame_ids, range_m."""

    stamp_ns: NDArray[np.int64]
    log_ns: NDArray[np.int64]
    frame_ids: list[str]
    range_m: NDArray[np.float64]


@dataclass
class Collected:
    """Per-role decoded data; ``dropped`` counts undecodable messages per topic."""

    joints: JointBatch
    imu: ImuBatch | None
    ranges: dict[str, RangeRaw]
    dropped: dict[str, int] = field(default_factory=dict)
    fast: int = 0
    mapping: TopicMapping = field(default_factory=TopicMapping)
    """The mapping read with: the one asked for, absent default topics resolved."""


def _topic_list(infos: dict[str, TopicInfo]) -> str:
    if not infos:
        return "none"
    return ", ".join(f"{t} ({i.msgtype or '?'})" for t, i in sorted(infos.items()))


def require_joint_topic(path: Path, infos: dict[str, TopicInfo], topic: str,
                        problems: list[str] | None = None) -> TopicInfo:
    """The joint-state topic's info, or a :class:`MissingTopicError` listing what exists
    (and the first problem the reader met, e.g. a damaged or truncated file)."""
    if topic in infos:
        return infos[topic]
    if problems:
        damage = problems[0].split(": ", 1)[-1]
        raise MissingTopicError(
            f"{path}: no joint-state topic {topic}; topics found: {_topic_list(infos)}; the "
            f"file is damaged ({damage}); recover a complete copy of the log",
            path=path, topic=topic)
    likely = [t for t, i in infos.items() if i.msgtype.endswith("/JointState")]
    hint = (f"; it has JointState topic(s) {likely}: pass --joint-states {likely[0]}" if likely
            else "; pass --joint-states TOPIC (or set [topics] joint_states in a --mapping "
                 "file)")
    raise MissingTopicError(
        f"{path}: no joint-state topic {topic}; topics found: {_topic_list(infos)}{hint}",
        path=path, topic=topic)


MAX_PREALLOC = 2_000_000
"""Rows preallocated from the log's message count at most (5.5 h at 100 Hz); then doubling."""


def _storage_files(path: Path) -> list[Path]:
    return [f for f in path.iterdir() if f.is_file()] if path.is_dir() else [path]


class _JointRows:
    """Joint batches appended into preallocated (capacity, J) arrays.

    Sized from the log's own message count when it has one, so the decoded telemetry exists
    once in memory (no list-of-parts + concatenation copy); grows by doubling otherwise.
    Column-major (Fortran order): every joint's column is contiguous, as the column-wise
    repairs and the Parquet export (one Arrow buffer per column, no copy) read them.
    """

    def __init__(self, capacity: int, nj: int) -> None:
        cap = max(int(capacity), 1024)
        self.n = 0
        self.stamp = np.empty(cap, np.int64)
        self.log = np.empty(cap, np.int64)
        self.values = [np.empty((cap, nj), order="F") for _ in range(3)]
        self.missing = np.zeros(nj, np.int64)
        self.fast = 0
        self.malformed = 0
        self.extra: set[str] = set()

    def _grow(self, need: int) -> None:
        cap = max(2 * self.stamp.size, need)
        for name in ("stamp", "log"):
            new = np.empty(cap, np.int64)
            new[: self.n] = getattr(self, name)[: self.n]
            setattr(self, name, new)
        grown = []
        for arr in self.values:
            new2 = np.empty((cap, arr.shape[1]), order="F")
            new2[: self.n] = arr[: self.n]
            grown.append(new2)
        self.values = grown

    def append(self, part: JointBatch) -> None:
        k = part.stamp_ns.size
        if self.n + k > self.stamp.size:
            self._grow(self.n + k)
        sl = slice(self.n, self.n + k)
        self.stamp[sl] = part.stamp_ns
        self.log[sl] = part.log_ns
        for arr, src in zip(self.values, (part.position, part.velocity, part.effort),
                            strict=True):
            arr[sl] = src
        self.n += k
        self.missing += part.missing
        self.fast += part.fast
        self.malformed += part.malformed
        self.extra |= part.extra_names

    def result(self) -> JointBatch:
        """Views of the filled rows (no copy)."""
        n = self.n
        pos, vel, eff = (a[:n] for a in self.values)
        return JointBatch(self.stamp[:n], self.log[:n], pos, vel, eff, self.missing,
                          self.fast, self.malformed, self.extra)


def _decode_ranges(logs: NDArray[np.int64], payloads: Sequence[bytes], dec: GeneralDecoder,
                   out: RangeRaw) -> int:
    bad = 0
    stamps: list[int] = []
    keep: list[int] = []
    values: list[float] = []
    for i, payload in enumerate(payloads):
        try:
            msg: Any = dec(payload)
            fields = (stamp_ns(msg), str(msg.header.frame_id), float(msg.range))
        except Exception:
            bad += 1
            continue
        stamps.append(fields[0])
        out.frame_ids.append(fields[1])
        values.append(fields[2])
        keep.append(i)
    out.stamp_ns = np.concatenate([out.stamp_ns, np.asarray(stamps, np.int64)])
    out.log_ns = np.concatenate([out.log_ns, logs[keep]])
    out.range_m = np.concatenate([out.range_m, np.asarray(values, np.float64)])
    return bad


class BatchDecoder:
    """Decoders for the mapped topics of an opened log, one :class:`RawBatch` at a time.

    Set up from the log's topics (the joint-state topic must exist; a missing IMU topic is
    a warning). :meth:`decode` returns a joint or IMU part; Range messages are accumulated in
    ``ranges`` (role -> :class:`RangeRaw`) and undecodable ones counted in ``dropped``.
    """

    def __init__(self, source: LogSource, infos: dict[str, TopicInfo], mapping: TopicMapping,
                 joint_names: tuple[str, ...], path: Path, warnings: list[str],
                 *, fast: bool = True) -> None:
        mapping, self.notes = resolve_topics(mapping, {t: i.msgtype for t, i in infos.items()},
                                             path)
        warnings.extend(f"{path}: {note}" for note in self.notes)
        self.mapping = mapping
        self.roles = mapping.topics()
        self.log_joint_names = mapping.log_joint_names(joint_names)
        self.path = path
        self.infos = infos
        self.fast = fast
        self.js_info = require_joint_topic(path, infos, self.roles["joint_states"],
                                           source.report.warnings)
        self.decoders: dict[str, tuple[str, GeneralDecoder]] = {}
        for role, topic in self.roles.items():
            if topic not in infos:
                if role == "imu":
                    warnings.append(f"{path}: no IMU topic {topic}; attitude, gyro and accel "
                                    "are NaN")
                continue
            info = infos[topic]
            problem = role_type_problem(role, info.msgtype)
            if problem is not None:
                raise TopicTypeError(
                    f"{path}: topic {topic} cannot be the {role} topic: {problem}; map the "
                    f"right topic with --{role.replace('_', '-')} or in the mapping TOML",
                    path=path, topic=topic)
            store = build_typestore(info, mapping.msg_files, path, warnings)
            self.decoders[topic] = (role, GeneralDecoder(store, info.msgtype, info.encoding))
        js = self.js_info
        self.jdec = JointStateDecoder(js.encoding, self.log_joint_names,
                                      self.decoders[js.topic][1],
                                      fast=fast and js.msgtype == "sensor_msgs/msg/JointState")
        self.ranges: dict[str, RangeRaw] = {}
        self.dropped: dict[str, int] = {}
        self.joint_rows = 0
        self.imu_layouts: set[bytes] = set()  # IMU layouts checked against rosbags

    def topics(self) -> set[str]:
        """The topics to read."""
        return set(self.decoders)

    def decode(self, batch: RawBatch) -> tuple[str, JointBatch | ImuBatch | None]:
        """(role, part) for a joint-state or IMU batch; (role, None) for Range batches."""
        role, dec = self.decoders[batch.topic]
        if role == "joint_states":
            part = self.jdec.decode(batch.log_time_ns, batch.payloads)
            if self.joint_rows == 0 and part.stamp_ns.size == 0 and part.malformed:
                js = self.js_info
                raise TopicTypeError(
                    f"{self.path}: topic {js.topic} ({js.msgtype}) does not decode as "
                    "sensor_msgs/JointState (needs header, name, position, velocity, effort); "
                    "map the right topic with --joint-states", path=self.path, topic=js.topic)
            self.joint_rows += part.stamp_ns.size
            return role, part
        if role == "imu":
            fast_imu = self.fast and self.infos[batch.topic].msgtype == "sensor_msgs/msg/Imu"
            return role, decode_imu(batch.log_time_ns, batch.payloads, dec.encoding, dec,
                                    verified=self.imu_layouts,
                                    fast=fast_imu)
        raw = self.ranges.setdefault(role, RangeRaw(np.zeros(0, np.int64),
                                                    np.zeros(0, np.int64), [], np.zeros(0)))
        bad = _decode_ranges(batch.log_time_ns, batch.payloads, dec, raw)
        if bad:
            self.dropped[batch.topic] = self.dropped.get(batch.topic, 0) + bad
        return role, None


def joint_capacity(path: Path, info: TopicInfo) -> int:
    """Rows to preallocate: the log's own count, capped (a damaged count must not allocate
    EiB) by the storage size / 8 and :data:`MAX_PREALLOC`."""
    size_cap = sum(f.stat().st_size for f in _storage_files(path)) // 8 + 1024
    return min(info.count or 0, size_cap, MAX_PREALLOC)


def collect(source: LogSource, infos: dict[str, TopicInfo], mapping: TopicMapping,
            joint_names: tuple[str, ...], path: Path, warnings: list[str],
            progress: ProgressFn | None = None, *, fast: bool = True) -> Collected:
    """Decode every mapped topic present in the log (the joint-state topic must be)."""
    dec = BatchDecoder(source, infos, mapping, joint_names, path, warnings, fast=fast)
    joints = _JointRows(joint_capacity(path, dec.js_info), len(joint_names))
    imus: list[ImuBatch] = []
    for batch in source.batches(dec.topics(), progress):
        _role, part = dec.decode(batch)
        if isinstance(part, JointBatch):
            joints.append(part)
        elif part is not None:
            imus.append(part)
    jb = joints.result()
    del joints
    dropped = dict(dec.dropped)
    if jb.malformed:
        dropped[dec.js_info.topic] = jb.malformed
    imu = None
    if imus:
        imu = ImuBatch(np.concatenate([b.stamp_ns for b in imus]),
                       np.concatenate([b.log_ns for b in imus]),
                       np.concatenate([b.values for b in imus]),
                       sum(b.fast for b in imus), sum(b.malformed for b in imus))
        if imu.malformed:
            dropped[dec.roles["imu"]] = imu.malformed
    return Collected(jb, imu, dec.ranges, dropped, jb.fast + (imu.fast if imu else 0),
                     dec.mapping)
