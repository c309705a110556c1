"""Field-log writing: sensor streams -> MCAP / ROS 1 bag / ROS 2 bag.

In: :class:`SensorStreams` (joint states, IMU, calibration Range topics) built by the simulator
or by tests. Out: a log file or bag directory written by :func:`write_log`, deterministically
and atomically. Reading logs is :mod:`pipeline.ingest`'s job.
"""

from pipeline.logio.streams import ImuStream, JointStateStream, RangeStream, SensorStreams
from pipeline.logio.write import FORMATS, write_log

__all__ = [
    "FORMATS",
    "ImuStream",
    "JointStateStream",
    "RangeStream",
    "SensorStreams",
    "write_log",
]
