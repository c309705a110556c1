"""Errors of :mod:`pipeline.live`: every deliberate failure is a :class:`LiveError`.

Each message is one line naming the log and what to do; the CLI prints it on stderr and
exits 1.
"""

from __future__ import annotations

from pipeline.errors import OneLineError


class LiveError(OneLineError):
    """Base of every failure of ``swaylab watch``."""


class NoGrowthError(LiveError):
    """The log held no joint-state sample after the idle time: nothing is recording it."""


class LogReplacedError(LiveError):
    """The file being followed was replaced (another inode) or shrank under the watcher."""


class NotFollowableError(LiveError):
    """A log that cannot be followed live (not MCAP, sqlite3 bag storage, damaged)."""


class RobotMismatchError(LiveError):
    """The log's joint states name none, or only some, of the robot's joints."""
