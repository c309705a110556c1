"""Reader-facing containers: topic descriptions, raw message batches, loss reports.

In: nothing (types only). Out: :class:`TopicInfo`, :class:`RawBatch`, :class:`TimeRange`,
:class:`ReadReport` and the :class:`LogSource` protocol every reader implements.
Times here are recorder log times in int64 ns.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Protocol, overload

import numpy as np
from numpy.typing import NDArray

ProgressFn = Callable[[int, int], None]
"""``progress(done, total)`` in messages; total is 0 when unknown."""


@dataclass
class TopicInfo:
    """One topic of a log.

    Attributes:
        topic, msgtype (normalised ``pkg/msg/Type``), encoding (``cdr`` or ``ros1``).
        msgdef: embedded definition text ("" when the log has none); msgdef_format:
            ``msg`` or ``idl``. count: messages (None until read). first_ns, last_ns: log times.
        log_times_ns: (count,) int64, filled by :meth:`LogSource.scan` only.
    """

    topic: str
    msgtype: str
    encoding: str
    msgdef: str = ""
    msgdef_format: str = "msg"
    count: int | None = None
    first_ns: int | None = None
    last_ns: int | None = None
    log_times_ns: NDArray[np.int64] | None = None


class PayloadBlock(Sequence[bytes]):
    """K serialised messages of one length L, held as the rows of one (K, L) uint8 array.

    A sequence of ``bytes`` like a list of payloads (``block[i]`` copies row i); the
    vectorised decoders (:mod:`pipeline.ingest.fastpath`) use :attr:`rows` directly, which
    spares slicing every message out of its chunk and joining the copies again.
    """

    def __init__(self, rows: NDArray[np.uint8]) -> None:
        if rows.ndim != 2:
            raise ValueError(f"PayloadBlock rows must be (K, L), got shape {rows.shape}")
        self.rows = rows

    def __len__(self) -> int:
        return int(self.rows.shape[0])

    @overload
    def __getitem__(self, i: int) -> bytes: ...

    @overload
    def __getitem__(self, i: slice) -> PayloadBlock: ...

    def __getitem__(self, i: int | slice) -> bytes | PayloadBlock:
        if isinstance(i, slice):
            return PayloadBlock(self.rows[i])
        return self.rows[i].tobytes()

    def __iter__(self) -> Iterator[bytes]:
        for row in self.rows:
            yield row.tobytes()

    @property
    def width(self) -> int:
        """L, the length of every payload, bytes."""
        return int(self.rows.shape[1])


def join_payloads(parts: Iterable[Sequence[bytes]]) -> Sequence[bytes]:
    """One payload sequence from consecutive parts: a :class:`PayloadBlock` when every part
    is a block of the same width (one copy), else a list of bytes."""
    parts = [p for p in parts if len(p)]
    if parts and all(isinstance(p, PayloadBlock) for p in parts):
        blocks = [p for p in parts if isinstance(p, PayloadBlock)]
        if len({b.width for b in blocks}) == 1:
            return blocks[0] if len(blocks) == 1 else PayloadBlock(
                np.concatenate([b.rows for b in blocks]))
    out: list[bytes] = []
    for p in parts:
        out.extend(p)
    return out


@dataclass(frozen=True)
class RawBatch:
    """Consecutive serialised messages of one topic.

    Attributes: topic; log_time_ns (K,) int64; payloads: K message bodies (``bytes`` each;
    a list, or a :class:`PayloadBlock` when they share one length).
    """

    topic: str
    log_time_ns: NDArray[np.int64]
    payloads: Sequence[bytes]


@dataclass(frozen=True)
class TimeRange:
    """A span of recorder time, s, with the topics it concerns and why it is listed."""

    start_s: float
    end_s: float
    topics: tuple[str, ...]
    reason: str

    def describe(self) -> str:
        """``12.300–14.100 s (/joint_states): CRC mismatch`` style text."""
        topics = ", ".join(self.topics) if self.topics else "all topics"
        return f"{self.start_s:.3f}–{self.end_s:.3f} s ({topics}): {self.reason}"


@dataclass
class ReadReport:
    """What a reader could not read (lost) or read only partly (salvaged), and warnings."""

    lost: list[TimeRange] = field(default_factory=list)
    salvaged: list[TimeRange] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


class LogSource(Protocol):
    """A log opened for reading."""

    fmt: str
    report: ReadReport

    def topics(self) -> list[TopicInfo]:
        """Every topic with type and definition; counts where the log indexes them."""
        ...

    def scan(self, progress: ProgressFn | None = None) -> list[TopicInfo]:
        """Topics with counts and log times from a full pass (for ``inspect``)."""
        ...

    def batches(self, topics: set[str], progress: ProgressFn | None = None
                ) -> Iterator[RawBatch]:
        """Messages of ``topics`` in file order, a bounded batch at a time."""
        ...


def ns_to_s(ns: int) -> float:
    """int ns -> float s."""
    return ns * 1e-9


def scanned_topics(batches: Iterator[RawBatch],
                   topic_infos: Callable[[], dict[str, TopicInfo]]) -> list[TopicInfo]:
    """Run a full pass over ``batches``, then fill the topics ``topic_infos()`` returns (asked
    after the pass, which may discover channels) with their counts and log times (int64 ns);
    return them sorted by topic. A topic with no message gets count 0 and no first/last time."""
    times: dict[str, list[NDArray[np.int64]]] = {}
    for batch in batches:
        times.setdefault(batch.topic, []).append(batch.log_time_ns)
    infos = topic_infos()
    for topic, info in infos.items():
        arr = (np.concatenate(times[topic]).astype(np.int64) if topic in times
               else np.zeros(0, dtype=np.int64))
        info.count = int(arr.size)
        info.log_times_ns = arr
        info.first_ns = int(arr.min()) if arr.size else None
        info.last_ns = int(arr.max()) if arr.size else None
    return sorted(infos.values(), key=lambda t: t.topic)
