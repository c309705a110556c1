"""Decoded joint states and IMU of a log being recorded, on the joint-state clock.

In: the Schema, Channel and Message records of :mod:`pipeline.live.follow`, the topic
mapping and the robot's joint names (J). Out: :class:`LiveSamples`: the joint-state samples
not estimated yet and the ``keep_s`` seconds before them (stamps strictly increasing) with
the IMU beside them, handed out a few seconds at a time as a
:class:`~pipeline.ingest.telemetry.Telemetry` of the new rows and the ``keep_s`` before them
(:meth:`LiveSamples.window`; a backlog, the log's content when the watcher starts, so goes
through the estimate slice by slice), plus the count of samples taken so far.

Decoding is ingest's (:class:`~pipeline.ingest.collect.BatchDecoder`: the topic mapping with
its absent-default resolution, the vectorised CDR / ROS 1 decoders) on batches of the new
messages. The alignment is the live one, simpler than ingest's whole-log repair so that a
sample is usable as soon as it is read: a joint-state message whose header stamp does not
follow the last one taken is dropped (counted in ``dropped``); the IMU is slerped onto the
joint stamps (:func:`pipeline.ingest.align.resample_imu`) with its stamps as logged (no
clock model: ingest's is fitted on the whole log); rows past the newest IMU sample carry NaN
attitude until the next estimate. The final outputs are the full ingest's
(:mod:`pipeline.live.final`).
A log of another robot (joint names matching none or only some of the robot's) is refused
once its first second of joint states is read (:class:`~pipeline.live.errors.RobotMismatchError`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.ingest.collect import BatchDecoder
from pipeline.ingest.errors import MissingTopicError
from pipeline.ingest.fastpath import ImuBatch, JointBatch
from pipeline.ingest.mapping import TopicMapping
from pipeline.ingest.readers.base import RawBatch, ReadReport, TopicInfo
from pipeline.ingest.readers.mcap_reader import normalize_msgtype
from pipeline.ingest.telemetry import IngestMetadata, Telemetry
from pipeline.live.errors import LiveError, RobotMismatchError
from pipeline.live.follow import NewRecords

CHECK_NAMES_S = 1.0
"""Joint states read before the log's joint names are judged against the robot's, s."""
NO_TOPIC_S = 5.0
"""Log time a growing log may run without its joint-state topic before it is refused, s."""


class _Source:
    """The part of a :class:`~pipeline.ingest.readers.base.LogSource` the decoder uses."""

    def __init__(self) -> None:
        self.fmt = "mcap (live)"
        self.report = ReadReport()

    def topics(self) -> list[TopicInfo]:
        return []

    def scan(self, progress: Any = None) -> list[TopicInfo]:
        return []

    def batches(self, topics: set[str], progress: Any = None) -> Any:
        return iter(())


class LiveSamples:
    """The trailing samples of a log being recorded (module docstring).

    Args:
        path: the log (for messages). mapping: the topic mapping. joint_names: the robot's
        joints, (J,). robot_name: for the mismatch message. keep_s: seconds of samples kept.
    """

    def __init__(self, path: Path, mapping: TopicMapping, joint_names: Sequence[str],
                 robot_name: str, keep_s: float) -> None:
        self.path, self.mapping, self.names = path, mapping, tuple(joint_names)
        self.robot_name, self.keep_ns = robot_name, int(keep_s * 1e9)
        self.schemas: dict[int, Any] = {}
        self.channels: dict[int, Any] = {}
        self.decoder: BatchDecoder | None = None
        self.problem: str | None = None
        self.warnings: list[str] = []
        self._waiting: list[Any] = []
        nj = len(self.names)
        self.stamp_ns = np.zeros(0, np.int64)
        self.q, self.qd, self.effort = (np.zeros((0, nj)) for _ in range(3))
        self.imu_ns, self.imu = np.zeros(0, np.int64), np.zeros((0, 10))
        self.taken = self.dropped = 0
        self.done = 0
        self._missing = np.zeros(nj, np.int64)
        self._messages = 0
        self._extra: set[str] = set()
        self._first_ns: int | None = None
        self._names_checked = False

    @property
    def first_t_s(self) -> float:
        """The header stamp of the first joint-state sample read, s (0 before any)."""
        return 0.0 if self._first_ns is None else self._first_ns * 1e-9

    # ---------------------------------------------------------------- decoding
    def _infos(self) -> dict[str, TopicInfo]:
        infos: dict[str, TopicInfo] = {}
        for ch in self.channels.values():
            schema = self.schemas.get(ch.schema_id)
            fmt = "idl" if schema is not None and schema.encoding.endswith("idl") else "msg"
            infos.setdefault(ch.topic, TopicInfo(
                topic=ch.topic, msgtype=normalize_msgtype(schema.name) if schema else "",
                encoding=ch.message_encoding,
                msgdef=schema.data.decode("utf-8", "replace") if schema else "",
                msgdef_format=fmt))
        return infos

    def _build_decoder(self) -> None:
        """(Re)build the decoder over the topics known so far; without the joint-state
        topic yet, keep waiting (``problem`` says why)."""
        try:
            self.decoder = BatchDecoder(_Source(), self._infos(), self.mapping, self.names,
                                        self.path, self.warnings)
            self.problem = None
        except MissingTopicError as err:
            self.decoder, self.problem = None, str(err)

    def add(self, rec: NewRecords) -> int:
        """Decode the new records; returns the number of joint-state samples taken."""
        for s in rec.schemas:
            self.schemas[s.id] = s
        fresh = [c for c in rec.channels if c.id not in self.channels]
        for c in fresh:
            self.channels[c.id] = c
        if fresh or (self.decoder is None and rec.messages):
            self._build_decoder()
        self._waiting += rec.messages
        if self.decoder is None:
            if self._waiting and (self._waiting[-1].log_time - self._waiting[0].log_time
                                  > NO_TOPIC_S * 1e9):
                raise LiveError(f"{self.problem} (after {NO_TOPIC_S:g} s of the log)")
            return 0
        messages, self._waiting = self._waiting, []
        by_topic: dict[str, list[Any]] = {}
        for m in messages:
            ch = self.channels.get(m.channel_id)
            if ch is not None and ch.topic in self.decoder.decoders:
                by_topic.setdefault(ch.topic, []).append(m)
        before = self.taken
        for topic, msgs in by_topic.items():
            batch = RawBatch(topic, np.array([m.log_time for m in msgs], np.int64),
                             [bytes(m.data) for m in msgs])
            _, part = self.decoder.decode(batch)
            if isinstance(part, JointBatch):
                self._joints(part)
            elif isinstance(part, ImuBatch):
                self._imu(part)
        self._trim()
        return self.taken - before

    def _joints(self, part: JointBatch) -> None:
        self._missing += part.missing
        self._messages += int(part.stamp_ns.size + part.malformed)
        self._extra |= part.extra_names
        st = part.stamp_ns
        if st.size and self._first_ns is None:
            self._first_ns = int(st.min())
        last = int(self.stamp_ns[-1]) if self.stamp_ns.size else None
        keep = np.ones(st.size, bool)
        run = np.maximum.accumulate(st) if st.size else st
        keep[1:] = st[1:] > run[:-1]
        if last is not None:
            keep &= st > last
        self.dropped += int((~keep).sum())
        self.stamp_ns = np.concatenate([self.stamp_ns, st[keep]])
        self.q = np.concatenate([self.q, part.position[keep]])
        self.qd = np.concatenate([self.qd, part.velocity[keep]])
        self.effort = np.concatenate([self.effort, part.effort[keep]])
        self.taken += int(keep.sum())
        if not self._names_checked and self.stamp_ns.size and (
                int(self.stamp_ns[-1]) - (self._first_ns or 0) >= CHECK_NAMES_S * 1e9):
            self.check_names()

    def _imu(self, part: ImuBatch) -> None:
        st = part.stamp_ns
        order = np.argsort(st, kind="stable")
        st, vals = st[order], part.values[order]
        last = int(self.imu_ns[-1]) if self.imu_ns.size else None
        keep = np.ones(st.size, bool)
        keep[1:] = st[1:] > st[:-1]
        if last is not None:
            keep &= st > last
        self.imu_ns = np.concatenate([self.imu_ns, st[keep]])
        self.imu = np.concatenate([self.imu, vals[keep]])

    def _trim(self) -> None:
        """Keep the samples not estimated yet and the ``keep_s`` before them (and the IMU
        from just before those)."""
        n = self.stamp_ns.size
        if n:
            ref = self.stamp_ns[min(self.done, n - 1)]
            cut = min(int(np.searchsorted(self.stamp_ns, ref - self.keep_ns)), self.done)
            self.stamp_ns, self.q = self.stamp_ns[cut:], self.q[cut:]
            self.qd, self.effort = self.qd[cut:], self.effort[cut:]
            self.done -= cut
            icut = max(int(np.searchsorted(self.imu_ns, self.stamp_ns[0])) - 2, 0)
            self.imu_ns, self.imu = self.imu_ns[icut:], self.imu[icut:]

    @property
    def pending(self) -> int:
        """Samples read but not handed out by :meth:`window` yet."""
        return int(self.stamp_ns.size - self.done)

    def window(self, max_s: float) -> tuple[Telemetry, int]:
        """The next pending samples, at most ``max_s`` seconds of them, with the ``keep_s``
        before them: (their Telemetry, how many of its last rows are the pending ones);
        they count as handed out from now on."""
        st = self.stamp_ns
        b = max(int(np.searchsorted(st, st[self.done] + int(max_s * 1e9))), self.done + 1)
        a = int(np.searchsorted(st, st[b - 1] - self.keep_ns))
        n_new = b - self.done
        self.done = b
        return self.telemetry(a, b), n_new

    def check_names(self) -> None:
        """Refuse a log whose joint states lack some or all of the robot's joints."""
        self._names_checked = True
        if self._messages == 0:
            return
        lacking = [n for n, k in zip(self.names, self._missing, strict=True)
                   if k >= self._messages]
        if not lacking:
            return
        theirs = sorted(self._extra)
        shown = ", ".join(theirs[:6]) + (f" and {len(theirs) - 6} more" if len(theirs) > 6
                                         else "")
        if len(lacking) == len(self.names):
            what = f"name none of the {len(self.names)} joints of {self.robot_name}"
        else:
            what = (f"lack {len(lacking)} of the {len(self.names)} joints of "
                    f"{self.robot_name} ({', '.join(lacking[:6])}"
                    + (f" and {len(lacking) - 6} more" if len(lacking) > 6 else "") + ")")
        topic = self.decoder.js_info.topic if self.decoder is not None else "joint states"
        raise RobotMismatchError(
            f"{self.path}: the joint states on {topic} {what}"
            + (f"; the log names {shown}" if theirs else "")
            + ": a log of another robot? pass its robot file with --robot FILE (or rename "
              "the log's joints with --joint-names / --mapping)")

    # ---------------------------------------------------------------- output
    def telemetry(self, a: int = 0, b: int | None = None) -> Telemetry:
        """Kept rows [a, b) (default all) as Telemetry (IMU slerped onto the joint stamps; no
        Range series)."""
        from pipeline.ingest.align import resample_imu

        rows = slice(a, b)
        stamp = self.stamp_ns[rows]
        n = stamp.size
        roles = self.decoder.roles if self.decoder is not None else {}
        meta = IngestMetadata(source=str(self.path), format="mcap (live)", topics=dict(roles),
                              joint_names=self.names)
        if self.imu_ns.size >= 2 and n:
            res = resample_imu(stamp, self.imu_ns, self.imu, t0_ns=int(stamp[0]))
            quat, gyro, accel = res.quat, res.gyro, res.accel
        else:
            quat, gyro, accel = np.full((n, 4), np.nan), np.full((n, 3), np.nan), \
                np.full((n, 3), np.nan)
        return Telemetry((stamp * 1e-9).astype(np.float64), stamp.copy(), self.names,
                         self.q[rows].copy(), self.qd[rows].copy(), self.effort[rows].copy(),
                         quat, gyro, accel, {}, {}, meta)
