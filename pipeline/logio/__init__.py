"""Field-log writing: sensor streams -> MCAP / ROS 1 bag / ROS 2 bag.

In: :class:`SensorStreams` (joint states, IMU, calibration Range topics) built by the simulator
or by tests. Out: a log file or bag directory written by :func:`write_log`, deterministically
and atomically. Reading logs is :mod:`pipeline.ingest`'s job.

The names below are imported on first use (PEP 562): ``pipeline.logio.formats`` and
``pipeline.logio.topics`` stay light (no numpy, mcap or rosbags) for the command line.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pipeline.lazy import lazy_getattr

if TYPE_CHECKING:
    from pipeline.logio.formats import FORMATS
    from pipeline.logio.streams import ImuStream, JointStateStream, RangeStream, SensorStreams
    from pipeline.logio.write import write_log

_EXPORTS = {
    "FORMATS": "formats",
    "ImuStream": "streams",
    "JointStateStream": "streams",
    "RangeStream": "streams",
    "SensorStreams": "streams",
    "write_log": "write",
}

__all__ = [
    "FORMATS",
    "ImuStream",
    "JointStateStream",
    "RangeStream",
    "SensorStreams",
    "write_log",
]


__getattr__ = lazy_getattr(__name__, _EXPORTS)
