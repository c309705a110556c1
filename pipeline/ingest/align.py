"""Time alignment and repair: stamps sorted and de-duplicated per topic, joints repaired,
IMU resampled onto the joint-state clock.

In: decoded per-topic arrays (header stamps and log times in int64 ns, values). Out: clean,
strictly increasing stamps with the indices that select the kept samples, counts of what was
repaired (:class:`StampReport`), joint arrays without NaN, IMU arrays on the joint clock.

Rules:
- Clock jumps: the recorder's log time is one trusted clock for all topics. A message whose
  lag (log time − header stamp) differs from the topic's median lag by more than 1 s has a
  jumped header stamp; it is replaced by log time − median lag, and counted.
- Out of order: a stamp below the running maximum of earlier (log-time ordered) stamps.
  Stamps are then sorted (stable). Duplicates: equal stamps; the first-logged one is kept,
  and for joint states its NaN / absent joints are filled from the others with that stamp
  (:func:`merge_duplicates`: partial messages from one publisher per leg become one sample).
- Gaps: stamp steps longer than 3 median periods.
- NaN joint values (and joints missing from a message) are linearly interpolated in time from
  the same joint's valid samples (edges hold the nearest valid value).
- IMU: quaternions normalised (non-finite or zero-norm samples dropped), attitude resampled
  by slerp (:func:`pipeline.ingest.quaternions.slerp`), gyro and accelerometer by linear
  interpolation; joint samples more than half an IMU period outside the IMU's span get NaN
  (closer ones hold the end value).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from pipeline.ingest.quaternions import slerp

JUMP_THRESHOLD_NS = 1_000_000_000
GAP_FACTOR = 3.0
OFFSET_APPLY_NS = 5_000_000
"""IMU clock corrections below this (over the whole log) are reported, not applied."""


@dataclass
class StampReport:
    """Counts for one topic: out_of_order, duplicates, clock_jumps; gaps as (start, end) s;
    rate_hz = 1 / median period (NaN with fewer than two samples). dup_src: (d,) input indices
    of the dropped equal-stamp samples; dup_dst: (d,) output rows of the kept sample each
    duplicates (used to merge partial JointState messages)."""

    out_of_order: int = 0
    duplicates: int = 0
    clock_jumps: int = 0
    gaps: list[tuple[float, float]] = field(default_factory=list)
    rate_hz: float = float("nan")
    dup_src: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, np.intp))
    dup_dst: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, np.intp))


def median(values: NDArray[np.generic]) -> float:
    """The median of a non-empty 1-D array, as ``np.median`` (mean of the two middle values for
    an even count) but by ``np.partition``: ``np.median``'s NaN check imports ``numpy.ma``
    (~40 ms) on first use, a tenth of ingesting a 10-minute log from the shell."""
    x = np.asarray(values, dtype=np.float64)
    n = x.size
    if n == 0:
        raise ValueError("median of an empty array")
    if np.isnan(x).any():
        return float("nan")
    part = np.partition(x, [(n - 1) // 2, n // 2])
    return 0.5 * (float(part[(n - 1) // 2]) + float(part[n // 2]))


def repair_jumps(stamp_ns: NDArray[np.int64], log_ns: NDArray[np.int64], median_lag_ns: int
                 ) -> tuple[NDArray[np.int64], int]:
    """Header stamps (n,) ns with jumped ones replaced by log time − ``median_lag_ns``.

    A stamp jumped when its lag (log − stamp) differs from the median lag by > 1 s.
    Returns (a repaired copy, number of jumps).
    """
    stamps = stamp_ns.copy()
    jumped = np.abs(log_ns - stamps - median_lag_ns) > JUMP_THRESHOLD_NS
    stamps[jumped] = log_ns[jumped] - median_lag_ns
    return stamps, int(jumped.sum())


def median_lag(stamp_ns: NDArray[np.int64], log_ns: NDArray[np.int64]) -> int:
    """Integer median of log − stamp, ns (the upper median: exact, no float overflow)."""
    lag = log_ns - stamp_ns
    n = lag.size
    return int(np.partition(lag, n // 2)[n // 2])


def count_out_of_order(stamps: NDArray[np.int64], running_max: int | None = None) -> int:
    """Stamps (arrival order) below the maximum of all earlier ones (and of ``running_max``,
    the maximum of stamps that arrived before this array)."""
    if stamps.size == 0:
        return 0
    if running_max is not None:
        running = np.maximum.accumulate(np.concatenate([[running_max], stamps]))
        return int((stamps < running[:-1]).sum())
    running = np.maximum.accumulate(stamps)
    return int((stamps[1:] < running[:-1]).sum())


def sort_unique(stamps: NDArray[np.int64]
                ) -> tuple[NDArray[np.intp], NDArray[np.int64], NDArray[np.intp],
                           NDArray[np.intp]]:
    """Stable sort and de-duplication of (n,) stamps given in arrival order.

    Returns (idx, unique, dup_src, dup_dst): idx (m,) positions of the kept (first-arrived)
    samples in time order, unique (m,) their strictly increasing stamps, dup_src (d,)
    positions of the dropped equal-stamp samples, dup_dst (d,) output rows they duplicate.
    """
    order = np.argsort(stamps, kind="stable")
    ordered = stamps[order]
    keep = np.ones(stamps.size, dtype=bool)
    keep[1:] = ordered[1:] != ordered[:-1]
    dup_src = order[~keep].astype(np.intp)
    dup_dst = (np.cumsum(keep) - 1)[~keep].astype(np.intp)
    return order[keep].astype(np.intp), ordered[keep], dup_src, dup_dst


def stamp_stats(stamps: NDArray[np.int64]) -> tuple[float, list[tuple[float, float]]]:
    """(rate_hz, gaps) of strictly increasing stamps (m,) ns: 1 / median period (NaN with
    fewer than two samples) and the steps longer than 3 median periods as (start, end) s."""
    if stamps.size < 2:
        return float("nan"), []
    dt = np.diff(stamps)
    period = float(median(dt))
    rate = 1e9 / period if period > 0 else float("nan")
    big = np.flatnonzero(dt > GAP_FACTOR * period)
    return rate, [(stamps[i] * 1e-9, stamps[i + 1] * 1e-9) for i in big.tolist()]


def clean_stamps(stamp_ns: NDArray[np.int64], log_ns: NDArray[np.int64]
                 ) -> tuple[NDArray[np.intp], NDArray[np.int64], StampReport]:
    """Repair, sort and de-duplicate one topic's stamps.

    Args:
        stamp_ns: (n,) header stamps, ns. log_ns: (n,) log times, ns (same order).

    Returns:
        (idx, stamps, report): idx (m,) indices into the inputs of the kept samples in time
        order; stamps (m,) strictly increasing repaired stamps, ns.
    """
    rep = StampReport()
    if stamp_ns.size == 0:
        return np.zeros(0, np.intp), np.zeros(0, np.int64), rep
    arrival = np.argsort(log_ns, kind="stable")
    stamps, rep.clock_jumps = repair_jumps(stamp_ns[arrival], log_ns[arrival],
                                           median_lag(stamp_ns, log_ns))
    rep.out_of_order = count_out_of_order(stamps)
    idx, stamps, dup_src, dup_dst = sort_unique(stamps)
    rep.duplicates = int(dup_src.size)
    rep.dup_src, rep.dup_dst = arrival[dup_src].astype(np.intp), dup_dst
    rep.rate_hz, rep.gaps = stamp_stats(stamps)
    return arrival[idx].astype(np.intp), stamps, rep


def merge_duplicates(out: NDArray[np.float64], src: NDArray[np.float64],
                     rep: StampReport) -> tuple[int, int]:
    """Fill NaN entries of kept rows ``out`` (m, J) from their dropped equal-stamp rows.

    ``src`` (n, J) is the unsorted input; the first-logged duplicate wins. Returns
    (overlapping, disjoint): dropped rows that shared a finite joint with the kept row (true
    duplicates) and rows that did not (partial messages, e.g. one publisher per leg).
    """
    if rep.dup_src.size == 0:
        return 0, 0
    cand = src[rep.dup_src]
    kept = out[rep.dup_dst]
    overlap = (np.isfinite(kept) & np.isfinite(cand)).any(axis=1)
    fill = ~np.isfinite(kept) & np.isfinite(cand)
    rev = np.arange(cand.shape[0])[::-1]          # assignment: last wins -> first-logged wins
    rows, cols = np.nonzero(fill[rev])
    out[rep.dup_dst[rev][rows], cols] = cand[rev][rows, cols]
    return int(overlap.sum()), int((~overlap).sum())


def fill_nan(t: NDArray[np.float64], values: NDArray[np.float64]) -> NDArray[np.int64]:
    """Interpolate NaN entries of each column of ``values`` (N, J) in place over ``t`` (N,).

    Columns without any finite value are left NaN. Returns (J,) counts of filled entries.
    """
    bad = ~np.isfinite(values)
    filled = np.zeros(values.shape[1], dtype=np.int64)
    for j in np.flatnonzero(bad.any(axis=0)).tolist():
        ok = ~bad[:, j]
        if not ok.any():
            continue
        values[bad[:, j], j] = np.interp(t[bad[:, j]], t[ok], values[ok, j])
        filled[j] = int(bad[:, j].sum())
    return filled


@dataclass
class ImuOnJointClock:
    """quat (N, 4) xyzw, gyro (N, 3) rad/s, accel (N, 3) m/s², all NaN outside the IMU span;
    outside: number of joint samples outside; dropped: invalid quaternions removed."""

    quat: NDArray[np.float64]
    gyro: NDArray[np.float64]
    accel: NDArray[np.float64]
    outside: int
    dropped: int


def resample_imu(t_joint_ns: NDArray[np.int64], imu_ns: NDArray[np.int64],
                 values: NDArray[np.float64], *, t0_ns: int | None = None,
                 tol_s: float | None = None) -> ImuOnJointClock:
    """Resample IMU samples (strictly increasing ``imu_ns`` (M,), ``values`` (M, 10) with
    columns qx qy qz qw wx wy wz ax ay az) onto joint stamps ``t_joint_ns`` (N,).

    ``t0_ns``: time origin of the float computation (default the first joint stamp; pass the
    log's first one to resample a slice identically). ``tol_s``: hold distance beyond the IMU
    span, s (default half the median IMU period of ``imu_ns``)."""
    n = t_joint_ns.size
    nan3, nan4 = np.full((n, 3), np.nan), np.full((n, 4), np.nan)
    with np.errstate(over="ignore", invalid="ignore"):  # garbage values: dropped below
        norm = np.linalg.norm(values[:, :4], axis=1)
    valid = np.isfinite(norm) & (norm > 1e-6) & np.isfinite(values[:, 4:]).all(axis=1)
    dropped = int((~valid).sum())
    imu_ns, values, norm = imu_ns[valid], values[valid], norm[valid]
    if imu_ns.size < 2 or n == 0:
        return ImuOnJointClock(nan4, nan3, nan3.copy(), n, dropped)
    t0 = int(t_joint_ns[0]) if t0_ns is None else int(t0_ns)
    ti = (imu_ns - t0) * 1e-9
    tj = (t_joint_ns - t0) * 1e-9
    # within half a period of the ends: hold
    tol = 0.5 * float(median(np.diff(ti))) if tol_s is None else float(tol_s)
    inside = (tj >= ti[0] - tol) & (tj <= ti[-1] + tol)
    tq = np.clip(tj[inside], ti[0], ti[-1])
    quat = nan4.copy()
    if inside.any():
        quat[inside] = slerp(ti.astype(np.float64), values[:, :4] / norm[:, None], tq)
    gyro, accel = nan3.copy(), nan3.copy()
    for k in range(3):
        gyro[inside, k] = np.interp(tq, ti, values[:, 4 + k])
        accel[inside, k] = np.interp(tq, ti, values[:, 7 + k])
    return ImuOnJointClock(quat, gyro, accel, int((~inside).sum()), dropped)


@dataclass(frozen=True)
class ClockModel:
    """IMU clock -> joint clock: joint time = IMU stamp + offset_ns + drift · (IMU stamp − ref_ns).

    offset_ns: offset at ``ref_ns`` (the first IMU stamp), ns. drift: dimensionless rate
    difference (−40e-6 for an IMU clock running 40 ppm fast).
    """

    offset_ns: float
    drift: float
    ref_ns: int

    def apply(self, imu_ns: NDArray[np.int64]) -> NDArray[np.int64]:
        """IMU stamps (ns) mapped onto the joint clock (ns)."""
        shift = self.offset_ns + self.drift * (imu_ns - self.ref_ns).astype(np.float64)
        return imu_ns + np.round(shift).astype(np.int64)

    def max_abs_ns(self, imu_ns: NDArray[np.int64]) -> float:
        """Largest |shift| over the given stamps, ns."""
        span = float(imu_ns[-1] - self.ref_ns) if imu_ns.size else 0.0
        return max(abs(self.offset_ns), abs(self.offset_ns + self.drift * span))


def _binned_median(log: NDArray[np.int64], lag: NDArray[np.int64], edges: NDArray[np.float64]
                   ) -> NDArray[np.float64]:
    which = np.clip(np.searchsorted(edges, log, side="right") - 1, 0, edges.size - 2)
    out = np.full(edges.size - 1, np.nan)
    for b in range(edges.size - 1):
        sel = lag[which == b]
        if sel.size:
            out[b] = float(median(sel))
    return out


def clock_model(joint_stamp: NDArray[np.int64], joint_log: NDArray[np.int64],
                imu_stamp: NDArray[np.int64], imu_log: NDArray[np.int64]) -> ClockModel:
    """Estimate the IMU-to-joint clock relation through the one recorder clock.

    Lag = log time − header stamp. In each of up to 20 log-time bins, the median IMU lag minus
    the median joint lag is the offset to add to IMU stamps there; a straight line through the
    bin values (least squares) gives offset and drift. Assumes both topics reach the recorder
    with similar latency (their difference ends up in the offset).
    """
    lo = float(min(joint_log.min(), imu_log.min()))
    hi = float(max(joint_log.max(), imu_log.max()))
    nbins = int(np.clip(min(joint_log.size, imu_log.size) // 200, 1, 20))
    edges = np.linspace(lo, hi + 1.0, nbins + 1)
    d = (_binned_median(imu_log, imu_log - imu_stamp, edges)
         - _binned_median(joint_log, joint_log - joint_stamp, edges))
    ref = int(imu_stamp.min())
    ok = np.isfinite(d)
    if ok.sum() >= 3:
        # bin centre (recorder time) -> typical IMU stamp there, relative to ref
        centre = 0.5 * (edges[:-1] + edges[1:]) - lo
        x = centre + (lo - ref - float(median(imu_log - imu_stamp)))
        drift, offset = np.polyfit(x[ok], d[ok], 1)
        return ClockModel(float(offset), float(drift), ref)
    offset = median(imu_log - imu_stamp) - median(joint_log - joint_stamp)
    return ClockModel(offset, 0.0, ref)
