"""Reader-facing containers: topic descriptions, raw message batches, loss reports.

In: nothing (types only). Out: :class:`TopicInfo`, :class:`RawBatch`, :class:`TimeRange`,
:class:`ReadReport` and the :class:`LogSource` protocol every reader implements.
Times here are recorder log times in int64 ns.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Protocol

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


@dataclass(frozen=True)
class RawBatch:
    """Consecutive serialised messages of one topic.

    Attributes: topic; log_time_ns (K,) int64; payloads: K message bodies (bytes).
    """

    topic: str
    log_time_ns: NDArray[np.int64]
    payloads: list[bytes]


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
