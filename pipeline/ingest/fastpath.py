"""Vectorised decoding of JointState and Imu batches over the raw CDR / ROS 1 bytes.

In: a :class:`RawBatch` of serialised ``sensor_msgs/JointState`` (or ``Imu``) messages, their
encoding (``cdr`` little-endian, or ``ros1``), a general deserialiser for fallback, and the
robot's joint order. Out: a :class:`JointBatch` (arrays in robot joint order) or an
:class:`ImuBatch`.

How: a JointState's layout (frame_id, names, array lengths) is usually the same in every
message, so after parsing one *template* message the stamps and arrays of all messages with the
same length and the same name bytes sit at fixed offsets: stack them as an (n, L) uint8 array
and view the slices as int32/uint32/float64. Each template is checked once against the general
deserialiser; messages with another layout get their own template, and after eight layouts in
one batch (or a failed check, or big-endian CDR) the rest go through the general deserialiser.

CDR layout (offsets from 4, after the encapsulation header): sec i32, nanosec u32, frame_id
(u32 length incl. NUL + bytes), names (u32 count, then per name align-4, u32 length, bytes),
then three float64 sequences (align-4 u32 count, align-8 data). ROS 1: seq u32, sec u32,
nsec u32, frame_id (u32 length + bytes), names (u32 count + length-prefixed strings), three
float64 arrays (u32 count + unaligned data).
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pipeline.ingest.decode import imu_fields, joint_fields, stamp_ns
from pipeline.ingest.readers.base import PayloadBlock

_U32 = struct.Struct("<I")
_MAX_LAYOUTS = 8


@dataclass(frozen=True)
class _Layout:
    length: int
    names: tuple[str, ...]
    fixed: tuple[tuple[int, int], ...]  # byte ranges that must equal the template's
    arrays: tuple[tuple[int, int], ...]  # (offset, count) of position, velocity, effort
    template: bytes


def _align(pos: int, n: int, base: int) -> int:
    return base + (-(-(pos - base) // n)) * n


def layout(payload: bytes, encoding: str) -> _Layout | None:
    """Parse one JointState's layout; None if it is not a well-formed little-endian message."""
    try:
        if encoding == "cdr":
            if payload[1] != 1:  # CDR_LE (0x0001); big-endian goes the general way
                return None
            base, pos = 4, 12
        else:
            base, pos = 0, 12
        flen = _U32.unpack_from(payload, pos)[0]
        pos += 4 + flen
        al: Callable[[int, int], int] = (
            (lambda p, n: _align(p, n, base)) if encoding == "cdr" else (lambda p, n: p))
        pos = al(pos, 4)
        count = _U32.unpack_from(payload, pos)[0]
        pos += 4
        names: list[str] = []
        for _ in range(count):
            pos = al(pos, 4)
            n = _U32.unpack_from(payload, pos)[0]
            raw = payload[pos + 4:pos + 4 + n]
            names.append(raw.rstrip(b"\x00").decode("utf-8") if encoding == "cdr"
                         else raw.decode("utf-8"))
            pos += 4 + n
        names_end = pos
        arrays: list[tuple[int, int]] = []
        counts: list[tuple[int, int]] = []
        for _ in range(3):
            pos = al(pos, 4)
            k = _U32.unpack_from(payload, pos)[0]
            counts.append((pos, pos + 4))
            pos = al(pos + 4, 8) if k else pos + 4
            arrays.append((pos, k))
            pos += 8 * k
        if pos > len(payload) or len(payload) - pos > 8:
            return None
    except (IndexError, struct.error, UnicodeDecodeError):
        return None
    fixed = ((0, 4), (12, names_end), *counts) if encoding == "cdr" else (
        (12, names_end), *counts)
    return _Layout(len(payload), tuple(names), fixed, tuple(arrays), payload)


@dataclass
class JointBatch:
    """Decoded joint states in robot joint order (NaN where a message lacks a joint).

    Attributes:
        stamp_ns, log_ns: (n,) int64. position, velocity, effort: (n, J) float64.
        missing: (J,) int64 messages lacking each joint. fast: messages decoded vectorised.
        malformed: messages dropped (undecodable or inconsistent array lengths).
        extra_names: names in the log that are not robot joints.
    """

    stamp_ns: NDArray[np.int64]
    log_ns: NDArray[np.int64]
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    effort: NDArray[np.float64]
    missing: NDArray[np.int64]
    fast: int
    malformed: int
    extra_names: set[str]


class JointStateDecoder:
    """Stateful decoder for one topic (keeps templates across batches)."""

    def __init__(self, encoding: str, joint_names: Sequence[str],
                 general: Callable[[bytes], Any], *, fast: bool = True) -> None:
        self.encoding = encoding
        self.joints = tuple(joint_names)
        self.col = {n: j for j, n in enumerate(self.joints)}
        self.general = general
        self.fast_enabled = fast
        self.layouts: list[_Layout] = []
        self.verified: dict[int, bool] = {}

    def _verify(self, lay: _Layout) -> bool:
        key = id(lay)
        if key not in self.verified:
            try:
                names, pos, vel, eff = joint_fields(self.general(lay.template))
                arr = np.frombuffer(lay.template, np.uint8)[None, :]
                ok = names == list(lay.names) and all(
                    np.array_equal(_floats(arr, o, k)[0], ref, equal_nan=True)
                    for (o, k), ref in zip(lay.arrays, (pos, vel, eff), strict=True))
            except Exception:
                ok = False
            self.verified[key] = ok
        return self.verified[key]

    def _template_for(self, payload: bytes) -> _Layout | None:
        for lay in self.layouts:
            if lay.length == len(payload) and all(
                    payload[a:b] == lay.template[a:b] for a, b in lay.fixed):
                return lay
        if len(self.layouts) >= _MAX_LAYOUTS:
            return None
        new = layout(payload, self.encoding)
        if new is None or not self._verify(new):
            return None
        self.layouts.append(new)
        return new

    def decode(self, log_ns: NDArray[np.int64], payloads: Sequence[bytes]) -> JointBatch:
        """Decode one batch (see the module docstring)."""
        n, nj = len(payloads), len(self.joints)
        out = JointBatch(np.zeros(n, np.int64), np.asarray(log_ns, np.int64),
                         np.full((n, nj), np.nan), np.full((n, nj), np.nan),
                         np.full((n, nj), np.nan), np.zeros(nj, np.int64), 0, 0, set())
        keep = np.ones(n, dtype=bool)
        pending = np.arange(n)
        lengths = payload_lengths(payloads)
        while self.fast_enabled and pending.size:
            lay = self._template_for(payloads[int(pending[0])])
            if lay is None:
                break
            same = pending[lengths[pending] == lay.length]
            arr = payload_rows(payloads, same, lay.length)
            tmpl = np.frombuffer(lay.template, np.uint8)
            match = np.ones(same.size, dtype=bool)
            for a, b in lay.fixed:
                match &= (arr[:, a:b] == tmpl[a:b]).all(axis=1)
            rows, arr = same[match], arr[match]
            self._fill(out, rows, arr, lay)
            out.fast += rows.size
            done = np.zeros(n, dtype=bool)
            done[rows] = True
            pending = pending[~done[pending]]
        for i in pending.tolist():
            if not self._general(out, i, payloads[i]):
                keep[i] = False
        if not keep.all():
            out.malformed += int((~keep).sum())
            for key in ("stamp_ns", "log_ns", "position", "velocity", "effort"):
                setattr(out, key, getattr(out, key)[keep])
        return out

    def _cols(self, names: Sequence[str], out: JointBatch) -> tuple[NDArray[np.intp],
                                                                     NDArray[np.intp]]:
        src = [k for k, nm in enumerate(names) if nm in self.col]
        dst = [self.col[names[k]] for k in src]
        out.extra_names.update(nm for nm in names if nm not in self.col)
        return np.asarray(src, np.intp), np.asarray(dst, np.intp)

    def _fill(self, out: JointBatch, rows: NDArray[Any], arr: NDArray[np.uint8],
              lay: _Layout) -> None:
        if self.encoding == "cdr":
            sec = arr[:, 4:8].copy().view("<i4")[:, 0].astype(np.int64)
        else:
            sec = arr[:, 4:8].copy().view("<u4")[:, 0].astype(np.int64)
        nsec = arr[:, 8:12].copy().view("<u4")[:, 0].astype(np.int64)
        out.stamp_ns[rows] = sec * 1_000_000_000 + nsec
        src, dst = self._cols(lay.names, out)
        present = np.zeros(len(self.joints), dtype=bool)
        present[dst] = True
        out.missing += (~present).astype(np.int64) * rows.size
        identity = (src.size == len(self.joints) == len(lay.names)
                    and bool((src == dst).all()) and rows.size == out.stamp_ns.size)
        for (offset, count), target in zip(lay.arrays, (out.position, out.velocity, out.effort),
                                           strict=True):
            if count == len(lay.names) and src.size:
                if identity:  # the common case: every message, robot order
                    target[:] = _floats(arr, offset, count)
                else:
                    target[np.ix_(rows, dst)] = _floats(arr, offset, count)[:, src]

    def _general(self, out: JointBatch, i: int, payload: bytes) -> bool:
        try:
            msg = self.general(payload)
            names, pos, vel, eff = joint_fields(msg)
            out.stamp_ns[i] = stamp_ns(msg)
        except Exception:
            return False
        if pos.size != len(names):
            return False
        src, dst = self._cols(names, out)
        present = np.zeros(len(self.joints), dtype=bool)
        present[dst] = True
        out.missing += ~present
        for values, target in zip((pos, vel, eff), (out.position, out.velocity, out.effort),
                                  strict=True):
            if values.size == len(names):
                target[i, dst] = values[src]
        return True


def payload_lengths(payloads: Sequence[bytes]) -> NDArray[np.int64]:
    """(n,) byte length of every payload."""
    if isinstance(payloads, PayloadBlock):
        return np.full(len(payloads), payloads.width, dtype=np.int64)
    return np.array(list(map(len, payloads)), dtype=np.int64)


def payload_rows(payloads: Sequence[bytes], rows: NDArray[Any], length: int
                 ) -> NDArray[np.uint8]:
    """(len(rows), length) uint8: the payloads at ``rows`` (each ``length`` bytes long)."""
    if isinstance(payloads, PayloadBlock):
        return payloads.rows if rows.size == len(payloads) else payloads.rows[rows]
    chosen = payloads if rows.size == len(payloads) else [payloads[i] for i in rows.tolist()]
    return np.frombuffer(b"".join(chosen), np.uint8).reshape(rows.size, length)


def _floats(arr: NDArray[np.uint8], offset: int, count: int) -> NDArray[np.float64]:
    """(n, count) float64 from bytes [offset, offset + 8·count) of every row."""
    return np.ascontiguousarray(arr[:, offset:offset + 8 * count]).view("<f8")


@dataclass
class ImuBatch:
    """Decoded IMU samples: stamp_ns, log_ns (n,) int64; values (n, 10) float64 with columns
    qx qy qz qw, wx wy wz (rad/s), ax ay az (m/s²); fast and malformed counts."""

    stamp_ns: NDArray[np.int64]
    log_ns: NDArray[np.int64]
    values: NDArray[np.float64]
    fast: int
    malformed: int


_IMU_COLS = np.r_[0:4, 13:16, 25:28]


def decode_imu(log_ns: NDArray[np.int64], payloads: Sequence[bytes], encoding: str,
               general: Callable[[bytes], Any], *, fast: bool = True,
               verified: set[bytes] | None = None) -> ImuBatch:
    """Vectorised Imu decoding for messages shaped like the first one; general otherwise.

    The first message's vectorised values are checked against the general deserialiser once
    per layout (length and frame_id bytes); ``verified`` keeps the layouts checked so far
    across the batches of one topic (None: check every batch)."""
    n = len(payloads)
    stamps = np.zeros(n, np.int64)
    values = np.full((n, 10), np.nan)
    keep = np.zeros(n, dtype=bool)
    n_fast = 0
    first = payloads[0] if n else b""
    offset = None
    if fast and n and len(first) >= 16 and (encoding == "ros1" or first[1] == 1):
        flen = _U32.unpack_from(first, 12)[0]
        offset = 16 + flen
        if encoding == "cdr":
            offset = _align(offset, 8, 4)
        if len(first) != offset + 8 * 37:
            offset = None
    if offset is not None:
        rows = np.flatnonzero(payload_lengths(payloads) == len(first))
        arr = payload_rows(payloads, rows, len(first))
        same = (arr[:, 12:16] == arr[0, 12:16]).all(axis=1)
        rows, arr = rows[same], arr[same]
        vals = _floats(arr, offset, 37)[:, _IMU_COLS]
        key = len(first).to_bytes(4, "little") + bytes(first[12:offset])
        if verified is not None and key in verified:
            ok = True
        else:
            try:
                ok = np.array_equal(vals[0], imu_fields(general(first)), equal_nan=True)
            except Exception:
                ok = False
            if ok and verified is not None:
                verified.add(key)
        if ok:
            kind = "<i4" if encoding == "cdr" else "<u4"
            sec = arr[:, 4:8].copy().view(kind)[:, 0].astype(np.int64)
            nsec = arr[:, 8:12].copy().view("<u4")[:, 0].astype(np.int64)
            stamps[rows] = sec * 1_000_000_000 + nsec
            values[rows] = vals
            keep[rows] = True
            n_fast = rows.size
    for i in np.flatnonzero(~keep).tolist():
        try:
            msg = general(payloads[i])
            values[i] = imu_fields(msg)
            stamps[i] = stamp_ns(msg)
            keep[i] = True
        except Exception:
            continue
    return ImuBatch(stamps[keep], np.asarray(log_ns, np.int64)[keep], values[keep], n_fast,
                    int((~keep).sum()))
