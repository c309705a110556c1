"""Batched CDR encoding of messages whose only varying fields are a header stamp and a trailing
block of numbers (no per-message Python serialiser on the hot path).

In: one message serialised by rosbags (the template: every constant string, sequence length
and padding already right), the (N,) header stamps in ns and the (N, K) numbers of the last
field(s). Out: N CDR messages as bytes, identical to what rosbags would serialise for each
sample (the tests check byte equality).

Why this is exact: in little-endian CDR (encapsulation ``00 01 00 00``) a message that starts
with ``std_msgs/Header`` has ``stamp.sec`` (int32) at byte 4 and ``stamp.nanosec`` (uint32) at
byte 8; when all strings and sequence lengths are the same in every message, every message has
the template's length and its fields sit at the template's offsets, so a last field holding K
numbers (float64, or uint8) occupies the template's final ``K * itemsize`` bytes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

_CDR_LE = b"\x00\x01\x00\x00"


def fixed_layout_payloads(template: bytes, values: NDArray[np.generic],
                          stamp_ns: NDArray[np.int64] | None = None) -> list[bytes]:
    """N messages: ``template`` with its trailing bytes replaced by each row of ``values``
    (float64 or uint8, shape (N, K)) and, when given, its header stamp by ``stamp_ns`` (N,).

    Raises:
        ValueError: the template is not little-endian CDR, or too short for the values.
    """
    if not template.startswith(_CDR_LE):
        raise ValueError("template is not little-endian CDR (encapsulation 00 01 00 00)")
    n = values.shape[0]
    dtype = np.dtype("<f8") if values.dtype.kind == "f" else np.dtype("u1")
    vals = np.ascontiguousarray(values.reshape(n, -1), dtype=dtype)
    width = vals.shape[1] * dtype.itemsize
    tpl = np.frombuffer(template, dtype=np.uint8)
    if width > tpl.size - 4 - (8 if stamp_ns is not None else 0):
        raise ValueError(f"template of {tpl.size} bytes cannot hold {width} value bytes")
    out = np.tile(tpl, (n, 1))
    out[:, tpl.size - width:] = vals.view(np.uint8).reshape(n, width)
    if stamp_ns is not None:
        sec, nsec = np.divmod(np.asarray(stamp_ns, dtype=np.int64), 1_000_000_000)
        out[:, 4:8] = sec.astype("<i4").view(np.uint8).reshape(n, 4)
        out[:, 8:12] = nsec.astype("<u4").view(np.uint8).reshape(n, 4)
    return [row.tobytes() for row in out]
