"""Log readers: raw messages per topic, in batches, with a record of what was damaged.

In: a :class:`pipeline.ingest.formats.DetectedLog`. Out: a :class:`LogSource` listing topics
(:class:`TopicInfo`) and yielding :class:`RawBatch` es of serialised messages; losses and
salvages are collected in its :class:`ReadReport`. Decoding is not done here.
"""

from __future__ import annotations

from pipeline.ingest.formats import DetectedLog
from pipeline.ingest.readers.base import LogSource, RawBatch, ReadReport, TimeRange, TopicInfo


def open_source(log: DetectedLog) -> LogSource:
    """The reader for ``log``'s format."""
    if log.fmt in ("mcap", "ros2-mcap") and not log.file_compressed:
        from pipeline.ingest.readers.mcap_reader import McapSource

        return McapSource(log)
    from pipeline.ingest.errors import UnreadableLogError
    from pipeline.ingest.readers.rosbags_reader import RosbagsSource

    try:
        return RosbagsSource(log)
    except UnreadableLogError as err:
        if log.fmt != "ros1":
            raise
        from pipeline.ingest.readers.ros1_salvage import Ros1SalvageSource

        cause = err.__cause__ or err
        salvage = Ros1SalvageSource(log, why=f"{type(cause).__name__}: {cause}")
        if not salvage.topics():
            raise
        return salvage


__all__ = ["LogSource", "RawBatch", "ReadReport", "TimeRange", "TopicInfo", "open_source"]
