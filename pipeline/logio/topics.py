"""Default topic names and message types of a swaylab field log (docs/formats.md, "Field logs").

In: nothing. Out: constants shared by the log writer (:mod:`pipeline.logio.write`) and the
ingest topic mapping (:mod:`pipeline.ingest.mapping`).
"""

from __future__ import annotations

JOINT_STATES_TOPIC = "/joint_states"
"""sensor_msgs/JointState, 50–100 Hz, 36 names, position rad, velocity rad/s, effort N·m."""

IMU_TOPIC = "/imu/data"
"""sensor_msgs/Imu, 100 Hz, body attitude in {W}, angular velocity, linear acceleration."""

CORNER_HEIGHTS_TOPIC = "/calibration/corner_heights"
"""sensor_msgs/Range, while static; ``header.frame_id`` = ``corner_k``; range in m."""

TIRE_COMPRESSION_TOPIC = "/calibration/tire_compression"
"""sensor_msgs/Range, while static; ``header.frame_id`` = ``tire_k``; compression in m."""

JOINT_STATE_TYPE = "sensor_msgs/msg/JointState"
IMU_TYPE = "sensor_msgs/msg/Imu"
RANGE_TYPE = "sensor_msgs/msg/Range"

DEFAULT_TOPICS: dict[str, str] = {
    "joint_states": JOINT_STATES_TOPIC,
    "imu": IMU_TOPIC,
    "corner_heights": CORNER_HEIGHTS_TOPIC,
    "tire_compression": TIRE_COMPRESSION_TOPIC,
}
"""Role -> topic name, the defaults of docs/formats.md."""
