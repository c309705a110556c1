"""Ingest: whatever log a field engineer hands over -> one time-aligned Telemetry.

In: an MCAP file (ros1 or ros2 profile), a ROS 1 bag, or a ROS 2 bag directory (sqlite3 or
mcap storage), and a topic mapping (default topics, TOML file, flags; docs/formats.md). Out:
:class:`Telemetry` on the joint-state clock in the robot's joint order, with
:class:`IngestMetadata` listing everything that was wrong with the file.

Modules: ``formats`` (detection), ``mapping``, ``readers`` (MCAP, rosbags), ``decode``
(general deserialiser), ``fastpath`` (vectorised JointState/Imu), ``collect`` (batch loop),
``align`` (stamps, repair, resampling), ``quaternions`` (batched slerp), ``telemetry``
(containers), ``outputs`` (output kinds and files), ``export`` (files), ``stream`` +
``windows`` (bounded-memory export to Parquet/CSV, window by window), ``errors``.

The names below are imported on first use (PEP 562), so importing a light module of this
package (``mapping``, ``outputs``, ``errors``) does not load numpy, mcap or rosbags.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pipeline.lazy import lazy_getattr

if TYPE_CHECKING:
    from pipeline.ingest.api import ingest
    from pipeline.ingest.mapping import TopicMapping
    from pipeline.ingest.stream import ingest_to_file
    from pipeline.ingest.telemetry import IngestMetadata, RangeSeries, Telemetry

_EXPORTS = {
    "ingest": "api",
    "TopicMapping": "mapping",
    "ingest_to_file": "stream",
    "IngestMetadata": "telemetry",
    "RangeSeries": "telemetry",
    "Telemetry": "telemetry",
}

__all__ = ["IngestMetadata", "RangeSeries", "Telemetry", "TopicMapping", "ingest",
           "ingest_to_file"]


__getattr__ = lazy_getattr(__name__, _EXPORTS)
