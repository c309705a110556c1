"""Write sensor streams as a field log: MCAP (ROS 2 CDR), ROS 1 bag, or ROS 2 bag directory.

In: :class:`pipeline.logio.streams.SensorStreams`, an output path and a format name.
Out: the log at that path (returned as a :class:`~pathlib.Path`).

Formats (``fmt``):

- ``"mcap"``: one ``.mcap`` file, profile ``ros2``, CDR messages, ``ros2msg`` schemas embedded,
  chunked with CRCs, message/chunk indexes, statistics and summary offsets
  (``mcap.writer.Writer``). ``compression``: ``"zstd"`` (default), ``"lz4"``, ``"none"``.
- ``"ros1"``: a ROS 1 ``.bag`` v2.0 (``rosbags.rosbag1.Writer``). ROS 1 has no zstd; the
  default ``"zstd"`` therefore writes lz4 chunks, ROS 1's fast codec. Also ``"lz4"``,
  ``"bz2"``, ``"none"``.
- ``"ros2"``: a ROS 2 bag directory, sqlite3 storage, metadata version 9
  (``rosbags.rosbag2.Writer``). ``"zstd"`` is rosbag2 per-message zstd compression; ``"none"``.
- ``"ros2-mcap"``: a ROS 2 bag directory with mcap storage; ``"zstd"`` compresses the chunks.

Messages of all topics are written in log-time order (ties: joint states, IMU, then Range
topics in the given order). The MCAP log time and publish time, and the bag timestamps, are the
streams' ``log_time_ns``; header stamps go into the messages.

Atomicity: the log is written under a fresh temporary directory next to the target and renamed
into place only once complete, so a failure never leaves a half-written log at ``path``. An
existing ``path`` is refused unless ``overwrite=True`` (it is then replaced after the new log is
complete).

Determinism: identical input gives byte-identical output. No wall-clock time is written:
the MCAP header's library field is ``swaylab <version>``; the rosbag2 ``metadata.yaml`` holds
only message times; the sqlite file's header and pages depend only on its content and on the
sqlite library version. What cannot be made identical across *library versions*: the mcap and
rosbags versions (the ``ros2-mcap`` header names ``rosbags-<version>``) and the sqlite
version number stored in the db3 header.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Literal

from mcap.exceptions import McapError
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag1.writer import WriterError as Ros1WriterError
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2.errors import WriterError as Ros2WriterError

from pipeline import __version__
from pipeline.logio.errors import LogExistsError, LogFormatError, LogWriteError
from pipeline.logio.formats import COMPRESSIONS, FORMATS
from pipeline.logio.serialize import OutTopic, serialize_streams, typestore_for, write_order
from pipeline.logio.streams import SensorStreams
from pipeline.logio.topics import DEFAULT_TOPICS

LogFormat = Literal["mcap", "ros1", "ros2", "ros2-mcap"]
LIBRARY = f"swaylab {__version__}"
"""The MCAP header's library field (no time, no host)."""


def _resolve_topics(streams: SensorStreams, topics: Mapping[str, str] | None) -> dict[str, str]:
    """Role/topic -> topic name: defaults, then ``topics`` (roles or Range topic names)."""
    resolved = {"joint_states": DEFAULT_TOPICS["joint_states"], "imu": DEFAULT_TOPICS["imu"]}
    allowed = {"joint_states", "imu", "corner_heights", "tire_compression"}
    allowed |= {r.topic for r in streams.ranges}
    for key, value in (topics or {}).items():
        if key not in allowed:
            raise LogFormatError(
                f"topics: unknown key {key!r}; use 'joint_states', 'imu', or a Range topic "
                f"of the streams ({sorted(allowed - {'joint_states', 'imu'})})"
            )
        if not isinstance(value, str) or not value.startswith("/"):
            raise LogFormatError(f"topics[{key!r}]: topic names start with '/', got {value!r}")
        resolved[key] = value
    for role in ("corner_heights", "tire_compression"):
        if role in resolved:  # a role key renames the Range stream on its default topic
            resolved.setdefault(DEFAULT_TOPICS[role], resolved.pop(role))
    names = [resolved["joint_states"]]
    if streams.imu is not None:
        names.append(resolved["imu"])
    names += [resolved.get(r.topic, r.topic) for r in streams.ranges]
    if len(set(names)) != len(names):
        raise LogFormatError(f"topics: two streams would share a topic: {names}")
    return resolved


def _write_mcap(path: Path, out: list[OutTopic], compression: str, chunk_size: int) -> None:
    ctype = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
             "none": CompressionType.NONE}[compression]
    with path.open("xb") as stream:
        writer = McapWriter(stream, chunk_size=chunk_size, compression=ctype,
                            enable_crcs=True, enable_data_crcs=True)
        writer.start(profile="ros2", library=LIBRARY)
        schema_ids: dict[str, int] = {}
        channel_ids: list[int] = []
        for t in out:
            if t.msgtype not in schema_ids:
                schema_ids[t.msgtype] = writer.register_schema(
                    name=t.msgtype, encoding="ros2msg", data=t.msgdef.encode()
                )
            channel_ids.append(writer.register_channel(
                topic=t.topic, message_encoding="cdr", schema_id=schema_ids[t.msgtype]
            ))
        topic_idx, msg_idx = write_order(out)
        for k, i in zip(topic_idx.tolist(), msg_idx.tolist(), strict=True):
            t = out[k]
            log = int(t.log_time_ns[i])
            writer.add_message(channel_ids[k], log_time=log, data=t.payloads[i],
                               publish_time=log, sequence=i)
        writer.finish()


def _write_ros1(path: Path, out: list[OutTopic], compression: str, chunk_size: int) -> None:
    writer = Ros1Writer(path)
    if compression in ("zstd", "lz4"):
        writer.set_compression(Ros1Writer.CompressionFormat.LZ4)
    elif compression == "bz2":
        writer.set_compression(Ros1Writer.CompressionFormat.BZ2)
    writer.chunk_threshold = chunk_size
    with writer:
        conns = [writer.add_connection(t.topic, t.msgtype, msgdef=t.msgdef, md5sum=t.digest)
                 for t in out]
        topic_idx, msg_idx = write_order(out)
        for k, i in zip(topic_idx.tolist(), msg_idx.tolist(), strict=True):
            writer.write(conns[k], int(out[k].log_time_ns[i]), out[k].payloads[i])


def _write_ros2(path: Path, out: list[OutTopic], compression: str, storage: str) -> None:
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    writer = Ros2Writer(path, version=9, storage_plugin=plugin)
    if compression == "zstd":
        mode = CompressionMode.STORAGE if storage == "mcap" else CompressionMode.MESSAGE
        writer.set_compression(mode, CompressionFormat.ZSTD)
    ts = typestore_for("cdr")
    with writer:
        conns = [writer.add_connection(t.topic, t.msgtype, typestore=ts) for t in out]
        topic_idx, msg_idx = write_order(out)
        for k, i in zip(topic_idx.tolist(), msg_idx.tolist(), strict=True):
            writer.write(conns[k], int(out[k].log_time_ns[i]), out[k].payloads[i])


def _install(tmp_log: Path, path: Path, workdir: Path) -> None:
    """Rename the finished ``tmp_log`` to ``path``, moving an old ``path`` aside first."""
    old = workdir / ".replaced"
    had_old = path.exists() or path.is_symlink()
    if had_old:
        os.replace(path, old)
    try:
        os.replace(tmp_log, path)
    except OSError:
        if had_old:
            os.replace(old, path)
        raise


def write_log(
    streams: SensorStreams,
    path: str | os.PathLike[str],
    fmt: str,
    *,
    topics: Mapping[str, str] | None = None,
    compression: str = "zstd",
    overwrite: bool = False,
    chunk_size: int = 1024 * 1024,
) -> Path:
    """Write ``streams`` to ``path`` as a ``fmt`` log; return the path written.

    Args:
        streams: validated sensor streams.
        path: output file (``mcap``, ``ros1``) or bag directory (``ros2``, ``ros2-mcap``).
        fmt: ``"mcap"``, ``"ros1"``, ``"ros2"`` or ``"ros2-mcap"`` (see the module docstring).
        topics: topic overrides keyed by role (``"joint_states"``, ``"imu"``,
            ``"corner_heights"``, ``"tire_compression"``) or by a Range stream's own topic;
            defaults are those of docs/formats.md.
        compression: see the module docstring; ``"none"`` disables compression.
        overwrite: replace an existing ``path`` (only after the new log is complete).
        chunk_size: target uncompressed chunk size in bytes (MCAP and ROS 1).

    Raises:
        LogFormatError: unknown ``fmt``, ``compression`` or topic key (usage error).
        LogExistsError: ``path`` exists and ``overwrite`` is False.
        LogWriteError: the directory is missing or unwritable, or a writer library failed.
    """
    if fmt not in FORMATS:
        raise LogFormatError(f"write_log: unknown format {fmt!r}; use one of {FORMATS}")
    if compression not in COMPRESSIONS[fmt]:
        raise LogFormatError(
            f"write_log: compression {compression!r} is not available for {fmt!r}; "
            f"use one of {COMPRESSIONS[fmt]}"
        )
    if not isinstance(streams, SensorStreams):
        raise LogFormatError("write_log: streams must be a pipeline.logio.SensorStreams")
    if chunk_size < 1024:
        raise LogFormatError(f"write_log: chunk_size {chunk_size} is below 1024 bytes")
    target = Path(path)
    if (target.exists() or target.is_symlink()) and not overwrite:
        raise LogExistsError(f"{target} exists; pass overwrite=True or choose a new path")
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise LogWriteError(f"{target}: directory {parent} does not exist; create it first")
    resolved = _resolve_topics(streams, topics)
    out = serialize_streams(streams, resolved, "ros1" if fmt == "ros1" else "cdr")
    try:
        workdir = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=parent))
    except OSError as err:
        raise LogWriteError(f"{target}: cannot write in {parent} ({err})") from err
    try:
        tmp_log = workdir / target.name
        if fmt == "mcap":
            _write_mcap(tmp_log, out, compression, chunk_size)
        elif fmt == "ros1":
            _write_ros1(tmp_log, out, compression, chunk_size)
        else:
            _write_ros2(tmp_log, out, compression, "mcap" if fmt == "ros2-mcap" else "sqlite3")
        _install(tmp_log, target, workdir)
    except (OSError, McapError, Ros1WriterError, Ros2WriterError) as err:
        raise LogWriteError(f"{target}: writing the {fmt} log failed ({err})") from err
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    return target
