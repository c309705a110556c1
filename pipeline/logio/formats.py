"""The log formats :func:`pipeline.logio.write.write_log` writes, and their compressions.

In: nothing. Out: constants, importable without numpy, mcap or rosbags (the command line
lists them in ``--help``).
"""

from __future__ import annotations

FORMATS: tuple[str, ...] = ("mcap", "ros1", "ros2", "ros2-mcap")
"""``mcap`` file, ROS 1 ``.bag``, ROS 2 bag directory (sqlite3), ROS 2 bag directory (mcap)."""

COMPRESSIONS: dict[str, tuple[str, ...]] = {
    "mcap": ("zstd", "lz4", "none"),
    "ros1": ("zstd", "lz4", "bz2", "none"),
    "ros2": ("zstd", "none"),
    "ros2-mcap": ("zstd", "none"),
}
"""Format -> accepted ``compression`` values (the first is the default)."""
