"""Errors of :mod:`pipeline.ingest`: every failure is a typed :class:`IngestError`.

Each message names the file, the topic where there is one, and what to do; the CLI prints it
as one line on stderr and exits 1. Lower-level errors (rosbags, mcap, sqlite3, OSError) are
wrapped with ``raise ... from err`` so ``--debug`` still shows their traceback.
"""

from __future__ import annotations

from pipeline.errors import OutputError, SwaylabError, UsageError


class IngestError(SwaylabError):
    """Base of every ingest failure.

    Attributes:
        path: the log (or mapping / output file) concerned, as given.
        topic: the topic concerned, or None.
    """

    def __init__(self, message: str, *, path: object = None, topic: str | None = None) -> None:
        super().__init__(" ".join(message.split()))  # always one line
        self.path = path
        self.topic = topic


def read_errors() -> tuple[type[BaseException], ...]:
    """Lower-level failures of the readers that are turned into :class:`UnreadableLogError`.

    A function, evaluated only when an exception reaches an ``except read_errors():`` clause,
    so the rosbags and mcap error classes are imported then and not at start-up.
    """
    import sqlite3
    import struct

    from mcap.exceptions import McapError
    from rosbags.rosbag1 import ReaderError as Ros1ReaderError
    from rosbags.rosbag2 import ReaderError as Ros2ReaderError
    from rosbags.serde import SerdeError
    from rosbags.typesys import TypesysError
    from zstandard import ZstdError

    return (OSError, EOFError, ValueError, KeyError, IndexError, struct.error,
            UnicodeDecodeError, McapError, ZstdError, RuntimeError, TypeError, sqlite3.Error,
            Ros1ReaderError, Ros2ReaderError, SerdeError, TypesysError)


def brief(err: BaseException, limit: int = 200) -> str:
    """``Type: message`` of a lower-level error on one line, at most ``limit`` characters."""
    text = " ".join(f"{type(err).__name__}: {err}".split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


class LogNotFoundError(IngestError):
    """The log path does not exist."""


class UnknownFormatError(IngestError):
    """The content is none of MCAP, ROS 1 bag, ROS 2 bag directory."""


class UnreadableLogError(IngestError):
    """The log is damaged beyond what can be salvaged (truncated index, corrupt database)."""


class MissingTopicError(IngestError):
    """A required topic (the joint states) is absent; the message lists the topics found."""


class TopicTypeError(IngestError):
    """A mapped topic carries a message type ingest cannot use for its role."""


class MessageDefinitionError(IngestError):
    """No usable message definition: not embedded, not in the default store, no .msg given."""


class MessageDecodeError(IngestError):
    """Messages that cannot be deserialised with their definition."""


class MissingJointError(IngestError):
    """A joint of the robot never appears in the joint-state messages."""


class PositionUnitsError(IngestError):
    """Joint positions that look like degrees, not radians; names the joints."""


class MappingError(IngestError):
    """A topic-mapping TOML file or flag that cannot be used."""


class MappingFlagError(MappingError, UsageError):
    """A topic-mapping command-line flag that cannot be used (a usage error, exit code 2)."""


class WindowError(IngestError, UsageError):
    """A streaming window length that is not a finite number of seconds in range (exit 2)."""


class EmptyLogError(IngestError):
    """A joint-state topic with no decodable message."""


class ExportError(IngestError, OutputError):
    """Telemetry that cannot be written to the requested output file."""
