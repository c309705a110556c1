"""Messages of a decompressed MCAP chunk located through its MessageIndex records (numpy).

In: the chunk's decompressed records ``buf`` (bytes), the raw MessageIndex record bodies that
follow the chunk, the known channel ids and which of them are wanted. Out: per wanted channel
its log times (int ns, file order) and its payloads, or None when the index cannot be trusted
to describe the chunk (the caller then parses it record by record).

Record layout (MCAP specification): a Message record is opcode 0x05, u64 length, then u16
channel id, u32 sequence, u64 log time, u64 publish time (22 bytes), then the payload; so the
payload of a record at chunk offset o spans ``[o + 31, o + 9 + length)``. The index is used
only when its records tile the whole chunk (nothing else, such as a Channel record, hides in
it) and name only known channels.

Payloads of one channel that share a length come out as one :class:`PayloadBlock`: a strided
view of ``buf`` when the records repeat at a constant stride (interleaved fixed-size topics),
else a gather (rows of the byte-wise sliding window view, copied once); other channels as a
list of ``bytes``.
"""

from __future__ import annotations

import struct
from collections.abc import Container, Sequence

import numpy as np
from numpy.lib.stride_tricks import as_strided, sliding_window_view
from numpy.typing import NDArray

from pipeline.ingest.readers.base import PayloadBlock

OP_MESSAGE = 0x05
MESSAGE_HEAD_BYTES = 31
"""Opcode (1) + length (8) + channel, sequence, log and publish time (22): payload offset."""

Staged = dict[int, tuple[list[int], Sequence[bytes]]]
"""Channel id -> (log times, payloads) of the chunk's wanted messages, in file order."""


def _u64(arr: NDArray[np.uint8], at: NDArray[np.int64]) -> NDArray[np.uint64]:
    """Little-endian u64 at each byte offset ``at`` (K,) of ``arr``."""
    return arr[at[:, None] + np.arange(8)].copy().view("<u8").ravel()


def _payloads(buf: bytes, arr: NDArray[np.uint8], start: NDArray[np.int64],
              end: NDArray[np.int64]) -> Sequence[bytes]:
    """The payloads ``buf[start[i]:end[i]]``: a block when they share one length."""
    width = end - start
    if start.size and (width == width[0]).all():
        w = int(width[0])
        stride = np.diff(start)
        if start.size == 1 or (stride == stride[0]).all():
            step = int(stride[0]) if start.size > 1 else w
            rows = as_strided(arr[int(start[0]):], shape=(start.size, w), strides=(step, 1),
                              writeable=False)
            return PayloadBlock(rows)
        # rows of the byte-wise sliding view: one copy of the payloads, no (K, w) index
        return PayloadBlock(sliding_window_view(arr, w)[start])
    return [buf[a:b] for a, b in zip(start.tolist(), end.tolist(), strict=True)]


def locate_messages(buf: bytes, indexes: list[bytes], known: Container[int],
                    wanted: Container[int], payloads: bool) -> Staged | None:
    """The wanted channels' messages of one chunk (module docstring), or None."""
    if not indexes:
        return None
    per_channel: dict[int, NDArray[np.int64]] = {}
    for raw in indexes:
        if len(raw) < 6:
            return None
        cid, nbytes = struct.unpack_from("<HI", raw, 0)
        if cid not in known or nbytes % 16 or 6 + nbytes > len(raw):
            return None
        pairs = np.frombuffer(raw, "<u8", count=nbytes // 8, offset=6).reshape(-1, 2)
        per_channel[cid] = np.sort(pairs[:, 1].astype(np.int64))
    every = np.sort(np.concatenate(list(per_channel.values())))
    n = len(buf)
    if every.size == 0 or every[0] != 0 or every[-1] + MESSAGE_HEAD_BYTES > n:
        return None
    arr = np.frombuffer(buf, np.uint8)
    ends = every + 9 + _u64(arr, every + 1).astype(np.int64)
    if (arr[every] != OP_MESSAGE).any() or ends[-1] != n or (ends[:-1] != every[1:]).any():
        return None
    staged: Staged = {}
    for cid, offs in per_channel.items():
        if cid not in wanted or offs.size == 0:
            continue
        chans = arr[offs[:, None] + 9 + np.arange(2)].copy().view("<u2").ravel()
        if (chans != cid).any():
            return None
        logs = _u64(arr, offs + 15).astype(np.int64).tolist()
        rec_end = offs + 9 + _u64(arr, offs + 1).astype(np.int64)
        data = (_payloads(buf, arr, offs + MESSAGE_HEAD_BYTES, rec_end) if payloads else [])
        staged[cid] = (logs, data)
    return staged
