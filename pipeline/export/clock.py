"""Which recorder log time each estimate sample gets in the export: its joint-state message's.

In: the samples' header stamps ``stamp_ns`` (N,) int64 (``Telemetry.stamp_ns``) and the raw
joint-state topic of the log (log times and CDR payloads). Out: (N,) int64 log times, ns.

The header stamp of a ``sensor_msgs/JointState`` is its first field: in CDR, after the 4-byte
encapsulation header, ``sec`` int32 then ``nanosec`` uint32 (read for all messages at once with
numpy, little- or big-endian as the encapsulation says). A sample whose stamp matches a message
gets that message's log time (the first logged, if repeated), so the estimate lines up with the
raw data in tools that plot by log time (Foxglove's default); a sample with no exact match
(a stamp ingest repaired) gets its stamp plus the median recorder latency.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

_STAMP_DTYPES = {0: np.dtype([("sec", "<i4"), ("nsec", "<u4")]),
                 1: np.dtype([("sec", ">i4"), ("nsec", ">u4")])}


def cdr_header_stamps(payloads: Sequence[bytes]) -> NDArray[np.int64]:
    """(K,) int64 ns: ``header.stamp`` of K CDR messages whose first field is a Header.

    Messages too short to hold a stamp give -1.
    """
    out = np.full(len(payloads), -1, dtype=np.int64)
    if not payloads:
        return out
    ok = np.array([len(b) >= 12 for b in payloads], dtype=bool)
    heads = b"".join(b[:12] for b in payloads if len(b) >= 12)
    raw = np.frombuffer(heads, dtype=np.uint8).reshape(-1, 12)
    big = raw[:, 1] == 0  # CDR_BE = 00 00, CDR_LE = 00 01
    stamps = np.empty(raw.shape[0], dtype=np.int64)
    for flag, dtype in _STAMP_DTYPES.items():
        rows = big if flag else ~big
        if rows.any():
            rec = np.ascontiguousarray(raw[rows, 4:12]).view(dtype).reshape(-1)
            stamps[rows] = rec["sec"].astype(np.int64) * 1_000_000_000 + rec["nsec"]
    out[ok] = stamps
    return out


def sample_log_times(stamp_ns: NDArray[np.int64], msg_stamp_ns: NDArray[np.int64],
                     msg_log_ns: NDArray[np.int64]) -> NDArray[np.int64]:
    """(N,) log time per sample (see the module docstring).

    Args:
        stamp_ns: (N,) sample header stamps, ns. msg_stamp_ns, msg_log_ns: (K,) header stamp
            and log time of each raw joint-state message, ns (-1 stamps are ignored).
    """
    keep = msg_stamp_ns >= 0
    stamps, logs = msg_stamp_ns[keep], msg_log_ns[keep]
    if stamps.size == 0:
        return stamp_ns.astype(np.int64).copy()
    order = np.lexsort((logs, stamps))  # by stamp, then earliest log time first
    stamps, logs = stamps[order], logs[order]
    first = np.concatenate([[True], stamps[1:] != stamps[:-1]])
    stamps, logs = stamps[first], logs[first]
    idx = np.clip(np.searchsorted(stamps, stamp_ns), 0, stamps.size - 1)
    hit = stamps[idx] == stamp_ns
    latency = int(np.median(logs - stamps))
    return np.where(hit, logs[idx], stamp_ns + latency).astype(np.int64)
