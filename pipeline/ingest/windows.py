"""Windowed alignment for the streaming export: stamps released window by window, joint rows
written once their NaN interpolation and IMU slerp are decided (see :mod:`pipeline.ingest.stream`).

In: decoded JointState / IMU parts in file order, and recorder times up to which the log has
been read. Out: :class:`Telemetry` chunks (rows on the joint-state clock, strictly increasing,
as :func:`pipeline.ingest.ingest` computes them) handed to a sink, plus the running counts the
metadata is built from. Uses the repair functions of :mod:`pipeline.ingest.align`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pipeline.ingest import align
from pipeline.ingest.api import DEGREES_LIMIT_RAD, degrees_error, missing_joint_error
from pipeline.ingest.fastpath import JointBatch
from pipeline.ingest.telemetry import IngestMetadata, Telemetry

EDGE_MARGIN_NS = 1_000_000_000
"""Extra recorder time waited past a window edge (file order vs log time, lag drift), ns."""
HOLD_BYTES = 64 * 2**20
"""Joint rows held back (waiting for a finite value or the IMU) at most, in bytes of values."""

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


class Growing:
    """A growing int64 vector (amortised doubling)."""

    def __init__(self) -> None:
        self.a, self.n = np.empty(1024, np.int64), 0

    def add(self, x: I64) -> None:
        """Append (k,) values."""
        if self.n + x.size > self.a.size:
            self.a = np.concatenate([self.a[: self.n], np.empty(self.n + x.size, np.int64)])
        self.a[self.n: self.n + x.size] = x
        self.n += x.size

    def view(self) -> I64:
        """The (n,) values so far (a view)."""
        return self.a[: self.n]


class TopicWindows:
    """One topic's stamp repair across windows (joint states: values (n, 3J); IMU (n, 10)).

    Keeps every raw (stamp, log) pair (16 B a message: median lag, clock model) and the
    released, repaired stamps (8 B); values only while pending or staged.
    """

    def __init__(self, width: int, groups: Sequence[slice]) -> None:
        self.groups = groups
        self.raw_stamp, self.raw_log, self.released = Growing(), Growing(), Growing()
        self.pend: list[tuple[I64, I64, F64]] = []
        self.st_stamp, self.st_val = np.zeros(0, np.int64), np.zeros((0, width))
        self.running_max: int | None = None
        self.edge: int | None = None
        self.last_log: int | None = None
        self.jumps = self.ooo = self.dups = self.partial = self.late = 0
        self._med = (-1, 0)
        self._lags = np.zeros(0, np.int64)  # log - stamp of the messages read, sorted

    def _median(self) -> int:
        """Median lag of every message read so far, ns (cached per count): the upper median
        of :func:`align.median_lag`, read off the lags kept sorted (each new batch sorted and
        merged in, not the whole log partitioned again at every window)."""
        n = self.raw_stamp.n
        if self._med[0] != n:
            done = self._lags.size
            new = np.sort(self.raw_log.view()[done:n] - self.raw_stamp.view()[done:n])
            self._lags = np.insert(self._lags, np.searchsorted(self._lags, new), new)
            self._med = (n, int(self._lags[n // 2]))
        return self._med[1]

    def add(self, stamp: I64, log: I64, values: F64) -> None:
        """Queue decoded messages (file order)."""
        if stamp.size:
            self.pend.append((stamp, log, values))
            self.raw_stamp.add(stamp)
            self.raw_log.add(log)
            hi = int(log.max())
            self.last_log = hi if self.last_log is None else max(self.last_log, hi)

    def step(self, upto_log: int | None) -> tuple[I64, F64]:
        """Release the stamps final once messages up to ``upto_log`` (None: all) are in.

        Returns (stamps (m,) strictly increasing ns, values (m, width)) de-duplicated and
        merged like :func:`align.clean_stamps` + :func:`align.merge_duplicates`.
        """
        if self.pend:
            st, lg, va = (np.concatenate(a) for a in zip(*self.pend, strict=True))
            take = lg <= upto_log if upto_log is not None else np.ones(st.size, bool)
            self.pend = [(st[~take], lg[~take], va[~take])] if not take.all() else []
            order = np.argsort(lg[take], kind="stable")
            st, lg, va = st[take][order], lg[take][order], va[take][order]
            st, jumps = align.repair_jumps(st, lg, self._median())
            self.jumps += jumps
            self.ooo += align.count_out_of_order(st, self.running_max)
            if st.size:
                top = int(st.max())
                self.running_max = top if self.running_max is None else max(top,
                                                                            self.running_max)
            self.st_stamp = np.concatenate([self.st_stamp, st])
            self.st_val = np.concatenate([self.st_val, va])
        cut = None
        if upto_log is not None and self.raw_stamp.n:
            cut = upto_log - self._median() - align.JUMP_THRESHOLD_NS - EDGE_MARGIN_NS
        rel = self.st_stamp < cut if cut is not None else np.ones(self.st_stamp.size, bool)
        if upto_log is not None and cut is None:
            rel[:] = False
        late = rel & (self.st_stamp < self.edge) if self.edge is not None else rel & False
        self.late += int(late.sum())
        s, v = self.st_stamp[rel & ~late], self.st_val[rel & ~late]
        self.st_stamp, self.st_val = self.st_stamp[~rel], self.st_val[~rel]
        if cut is not None:
            self.edge = cut if self.edge is None else max(cut, self.edge)
        idx, uniq, src, dst = align.sort_unique(s)
        out = v[idx]
        rep = align.StampReport(dup_src=src, dup_dst=dst)
        for k, g in enumerate(self.groups):
            overlap, disjoint = align.merge_duplicates(out[:, g], v[:, g], rep)
            if k == 0:
                self.dups, self.partial = self.dups + overlap, self.partial + disjoint
        if not self.groups:
            self.dups += int(src.size)
        self.released.add(uniq)
        return uniq, out

    def report(self) -> align.StampReport:
        """Totals as a :class:`align.StampReport` (rate and gaps from all released stamps)."""
        rate, gaps = align.stamp_stats(self.released.view())
        return align.StampReport(self.ooo, self.dups, self.jumps, gaps, rate)


def imu_valid(values: F64) -> NDArray[np.bool_]:
    """The sample filter of :func:`align.resample_imu`: finite, non-zero quaternion etc."""
    with np.errstate(over="ignore", invalid="ignore"):
        norm = np.linalg.norm(values[:, :4], axis=1)
    return np.isfinite(norm) & (norm > 1e-6) & np.isfinite(values[:, 4:]).all(axis=1)


class RowStreamer:
    """Window loop state: the joint row queue, the IMU queue, and the output sink."""

    def __init__(self, p: Path, js_topic: str, names: tuple[str, ...], has_imu: bool,
                 sink: Callable[[Telemetry], None], meta: IngestMetadata) -> None:
        self.p, self.js_topic, self.names, self.sink, self.meta = p, js_topic, names, sink, meta
        nj = len(names)
        self.nj = nj
        self.js = TopicWindows(3 * nj, [slice(0, nj), slice(nj, 2 * nj), slice(2 * nj, 3 * nj)])
        self.imu = TopicWindows(10, []) if has_imu else None
        self.q_stamp, self.q_val = np.zeros(0, np.int64), np.zeros((0, 3 * nj))
        self.i_stamp, self.i_val = np.zeros(0, np.int64), np.zeros((0, 10))
        self.imu_valid, self.imu_dropped = Growing(), 0
        self.model: align.ClockModel | None = None
        self.model_at = 0
        self.applied = False
        self.prev_t = np.full(3 * nj, np.nan)
        self.prev_v = np.full(3 * nj, np.nan)
        self.seen = np.zeros(3 * nj, bool)
        self.absent = np.zeros(3 * nj, bool)
        self.nan_before = np.zeros(nj, np.int64)
        self.filled = np.zeros(3, bool)
        self.peak = np.zeros(nj)
        self.missing = np.zeros(nj, np.int64)
        self.extra: set[str] = set()
        self.robot_source = "the robot"
        """Names the robot in a missing-joint error (``TopicMapping.robot_source``)."""
        self.malformed = self.fast = self.rows = self.outside = 0
        self.t0: int | None = None
        self.cap = max(HOLD_BYTES // (8 * 3 * nj + 8), 64)
        self._tol_at: tuple[int, bool, float] = (0, False, 0.0)
        self._final = False

    def feed_joints(self, part: JointBatch) -> None:
        """Queue a decoded JointState batch (values as (k, 3J): q, qd, effort)."""
        self.missing += part.missing
        self.extra |= part.extra_names
        self.malformed += part.malformed
        self.fast += part.fast
        self.js.add(part.stamp_ns, part.log_ns,
                    np.concatenate([part.position, part.velocity, part.effort], axis=1))

    def advance(self, role: str, upto: int | None) -> None:
        """Release ``role``'s stamps final at recorder time ``upto`` ns (None: the end),
        then write the rows that are ready."""
        if role == "imu" and self.imu is not None:
            s, v = self.imu.step(upto)
            ok = imu_valid(v)
            self.imu_dropped += int((~ok).sum())
            self.imu_valid.add(s[ok])
            self.i_stamp = np.concatenate([self.i_stamp, s[ok]])
            self.i_val = np.concatenate([self.i_val, v[ok]])
            self._fit_clock(upto is None)
        elif role == "joint_states":
            if self.imu is not None:
                self._fit_clock(False)
            s, v = self.js.step(upto)
            self.q_stamp = np.concatenate([self.q_stamp, s])
            self.q_val = np.concatenate([self.q_val, v])
            if upto is None:
                never = [j for j in range(self.nj) if not self.seen[j]
                         and not np.isfinite(self.q_val[:, j]).any()]
                if never:
                    absent = any(self.missing[j] == self.js.raw_stamp.n for j in never)
                    raise missing_joint_error(self.p, self.js_topic,
                                              [self.names[j] for j in never], absent,
                                              self.meta.joint_log_names, self.extra,
                                              n_joints=self.nj, robot_source=self.robot_source)
        self._final = upto is None and role == "joint_states"
        self._write(self._writable(self._final))

    def _fit_clock(self, final: bool) -> None:
        """Re-fit the IMU clock model when the IMU count doubled (or at the end); switch its
        application on (for good) once it exceeds 5 ms over the released IMU stamps."""
        assert self.imu is not None
        n = self.imu.raw_stamp.n
        if n and self.js.raw_stamp.n and (self.model is None or final or n >= 2 * self.model_at):
            self.model_at = n
            self.model = align.clock_model(self.js.raw_stamp.view(), self.js.raw_log.view(),
                                           self.imu.raw_stamp.view(), self.imu.raw_log.view())
        rel = self.imu.released.view()
        if self.model is not None and rel.size and (
                self.model.max_abs_ns(rel) > align.OFFSET_APPLY_NS):
            self.applied = True

    def _mapped(self, stamps: I64) -> I64:
        """IMU stamps on the joint clock (when the clock model is applied), ns."""
        return self.model.apply(stamps) if self.applied and self.model is not None else stamps

    def _writable(self, final: bool) -> int:
        """Rows of the queue that can be written now."""
        n = self.q_stamp.size
        if final or n == 0:
            return n
        fin = np.isfinite(self.q_val)
        has = fin.any(axis=0)
        last = np.where(has, n - np.argmax(fin[::-1], axis=0), 0)
        wait = ~self.absent & (self.seen | has)
        n_nan = int(last[wait].min()) if wait.any() else n
        if (~self.seen & ~has & ~self.absent).any():
            n_nan = 0  # a column never finite yet: its first value may fill all these rows
        n_imu = n
        if self.imu is not None:
            ends = self._mapped(self.i_stamp[-1:])
            n_imu = int(np.searchsorted(self.q_stamp, ends[0])) if self.i_stamp.size > 1 else 0
        ready = min(n_nan, n_imu)
        if n > self.cap:
            never = ~(self.seen | has) & ~self.absent
            if never[: self.nj].any():
                names = [self.names[j] for j in np.flatnonzero(never[: self.nj])]
                raise missing_joint_error(self.p, self.js_topic, names, False,
                                          self.meta.joint_log_names, self.extra,
                                          n_joints=self.nj, robot_source=self.robot_source)
            self.absent |= never
            # the IMU hold is kept unless the IMU lags far behind (or stopped)
            ready = max(ready, min(n - self.cap // 2, n_imu if n < 4 * self.cap else n))
        return ready

    def _write(self, n: int) -> None:
        if n == 0:
            return
        stamp, vals = self.q_stamp[:n], self.q_val[:n].copy()
        t_all = (self.q_stamp * 1e-9).astype(np.float64)
        fin = np.isfinite(self.q_val)
        bad = ~fin[:n]
        nj = self.nj
        self.nan_before += bad[:, :nj].sum(axis=0)
        for c in np.flatnonzero(bad.any(axis=0)).tolist():
            xp, fp = t_all[fin[:, c]], self.q_val[fin[:, c], c]
            if np.isfinite(self.prev_t[c]):  # the last finite value already written
                xp = np.concatenate([[self.prev_t[c]], xp])
                fp = np.concatenate([[self.prev_v[c]], fp])
            if xp.size:
                vals[bad[:, c], c] = np.interp(t_all[:n][bad[:, c]], xp, fp)
                self.filled[c // nj] = True
        done = fin[:n]
        self.seen |= done.any(axis=0)
        cols = np.flatnonzero(done.any(axis=0))  # each one's last finite row, all at once
        last = n - 1 - np.argmax(done[::-1, cols], axis=0)
        self.prev_t[cols], self.prev_v[cols] = t_all[last], self.q_val[last, cols]
        q = vals[:, :nj]
        self.peak = np.maximum(self.peak, np.where(np.isfinite(q), np.abs(q), 0.0).max(axis=0))
        deg = [(nm, float(self.peak[j])) for j, nm in enumerate(self.names)
               if self.peak[j] > DEGREES_LIMIT_RAD]
        if deg:
            raise degrees_error(self.p, self.js_topic, deg)
        if self.t0 is None:
            self.t0 = int(stamp[0])
        quat, gyro, accel = self._imu_rows(stamp)
        t = (stamp * 1e-9).astype(np.float64)
        self.sink(Telemetry(t, stamp, self.names, q, vals[:, nj: 2 * nj], vals[:, 2 * nj:],
                            quat, gyro, accel, {}, {}, self.meta))
        self.rows += n
        self.q_stamp, self.q_val = self.q_stamp[n:], self.q_val[n:]

    def _tol(self, t0: int) -> float:
        """Half the median period of the valid IMU stamps so far, s (as resample_imu over the
        whole log; re-computed when their number doubled, the mapping changed, at the end)."""
        n, (at, applied, tol) = self.imu_valid.n, self._tol_at
        if n != at and (n >= 2 * at or applied != self.applied or self._final):
            valid = self._mapped(self.imu_valid.view())
            tol = 0.5 * float(align.median(np.diff((valid - t0) * 1e-9))) if n > 1 else 0.0
            self._tol_at = (n, self.applied, tol)
        return tol

    def _imu_rows(self, stamp: I64) -> tuple[F64, F64, F64]:
        n, t0 = stamp.size, int(stamp[0]) if self.t0 is None else self.t0
        if self.imu is None or self.imu.raw_stamp.n == 0:
            return np.full((n, 4), np.nan), np.full((n, 3), np.nan), np.full((n, 3), np.nan)
        mapped = self._mapped(self.i_stamp)
        res = align.resample_imu(stamp, mapped, self.i_val, t0_ns=t0, tol_s=self._tol(t0))
        self.outside += res.outside
        keep = max(int(np.searchsorted(mapped, stamp[-1], side="right")) - 2, 0)
        self.i_stamp, self.i_val = self.i_stamp[keep:], self.i_val[keep:]
        return res.quat, res.gyro, res.accel
