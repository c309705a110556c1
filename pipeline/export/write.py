"""Write the export MCAP: the log's topics and the estimate's, merged in log-time order.

In: the channels (topic, type, definition) and their messages as blocks of CDR payloads
(:func:`write_mcap_blocks`, streamed: one block in memory at a time) or whole topics
(:func:`write_mcap`, :class:`~pipeline.logio.serialize.OutTopic`), each topic's schema
encoding (``ros2msg`` default, ``ros2idl``), MCAP metadata records and the output path.
Out: one MCAP file, profile ``ros2``, zstd chunks with CRCs, message and chunk indexes,
statistics and summary (``mcap.writer.Writer``), written under a temporary name and renamed
when complete (:func:`pipeline.fileio.outputs.atomic_file`), with the metadata record
``swaylab_output`` that marks it as an export (:data:`EXPORT`). Within a block, ties in log time
keep the channel order given, then message order, so identical input gives byte-identical
output.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
from mcap.exceptions import McapError
from mcap.writer import CompressionType, Writer
from numpy.typing import NDArray

from pipeline import __version__
from pipeline.export.errors import ExportWriteError
from pipeline.fileio.markers import mcap_marker
from pipeline.fileio.outputs import atomic_file
from pipeline.logio.serialize import OutTopic

LIBRARY = f"swaylab {__version__} export"
EXPORT = "export"
"""The output marker of an export (a metadata record ``swaylab_output``, :mod:`pipeline.fileio.
markers`): ``--overwrite`` replaces only an MCAP carrying it, never a field log."""


Channel = tuple[str, str, str]
"""(topic, ROS 2 type name, message definition text) of one channel."""
Block = list[tuple[int, NDArray[np.int64], Sequence[bytes]]]
"""Messages written together: (channel index, (K,) int64 log times, K CDR payloads) groups."""


def write_mcap_blocks(path: Path, channels: Sequence[Channel], blocks: Iterable[Block], *,
                      schema_encoding: Mapping[str, str] | None = None,
                      metadata: Mapping[str, Mapping[str, str]] | None = None,
                      chunk_size: int = 1 << 20) -> int:
    """Write the ``channels`` and their messages, block by block, to ``path``; return the
    number of messages.

    Each block's messages are written in log-time order (ties: channel order, then the
    channel's message order); blocks are written as they come, so memory is one block's
    messages (blocks that follow each other in time give a file in log-time order).
    ``schema_encoding`` maps a topic to its definition's encoding (default ``ros2msg``);
    ``metadata`` maps a record name to its string key/values. Check ``path`` first with
    :func:`pipeline.fileio.outputs.check_output_file`.

    Raises:
        ExportWriteError: the MCAP library or the file system failed.
    """
    encodings = dict(schema_encoding or {})
    total = 0
    try:
        with atomic_file(path) as tmp, tmp.open("wb") as stream:
            writer = Writer(stream, chunk_size=chunk_size, compression=CompressionType.ZSTD,
                            enable_crcs=True, enable_data_crcs=True)
            writer.start(profile="ros2", library=LIBRARY)
            schema_ids: dict[tuple[str, str, str], int] = {}
            ids: list[int] = []
            for topic, msgtype, msgdef in channels:
                enc = encodings.get(topic, "ros2msg")
                key = (msgtype, enc, msgdef)
                if key not in schema_ids:
                    schema_ids[key] = writer.register_schema(name=msgtype, encoding=enc,
                                                             data=msgdef.encode())
                ids.append(writer.register_channel(topic=topic, message_encoding="cdr",
                                                   schema_id=schema_ids[key]))
            sequence = [0] * len(channels)
            for block in blocks:
                total += _write_block(writer, ids, sequence, block)
            for name, values in (metadata or {}).items():
                writer.add_metadata(name, dict(values))
            writer.add_metadata(*mcap_marker(EXPORT))
            writer.finish()
    except McapError as err:
        raise ExportWriteError(f"{path}: writing the MCAP failed ({err})") from err
    return total


def _write_block(writer: Writer, ids: list[int], sequence: list[int], block: Block) -> int:
    """Add one block's messages in (log time, channel, message) order; the messages added."""
    groups = [g for g in block if len(g[2])]
    if not groups:
        return 0
    chan = np.concatenate([np.full(len(g[2]), g[0], dtype=np.int64) for g in groups])
    item = np.concatenate([np.arange(len(g[2]), dtype=np.int64) for g in groups])
    group = np.concatenate([np.full(len(g[2]), k, dtype=np.int64)
                            for k, g in enumerate(groups)])
    log = np.concatenate([np.asarray(g[1], dtype=np.int64) for g in groups])
    for k in np.lexsort((item, group, chan, log)).tolist():
        c, data = int(chan[k]), groups[int(group[k])][2][int(item[k])]
        t = int(log[k])
        writer.add_message(ids[c], log_time=t, data=data, publish_time=t,
                           sequence=sequence[c])
        sequence[c] += 1
    return len(log)


def write_mcap(path: Path, topics: Sequence[OutTopic], *,
               schema_encoding: Mapping[str, str] | None = None,
               metadata: Mapping[str, Mapping[str, str]] | None = None,
               chunk_size: int = 1 << 20) -> Path:
    """Write ``topics`` (in memory) to ``path`` as one block of :func:`write_mcap_blocks`;
    return the path.

    Raises:
        ExportWriteError: the MCAP library or the file system failed.
    """
    channels = [(t.topic, t.msgtype, t.msgdef) for t in topics]
    block: Block = [(k, t.log_time_ns, t.payloads) for k, t in enumerate(topics)]
    write_mcap_blocks(path, channels, [block], schema_encoding=schema_encoding,
                      metadata=metadata, chunk_size=chunk_size)
    return path
