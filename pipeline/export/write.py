"""Write the export MCAP: the log's topics and the estimate's, merged in log-time order.

In: the topics (:class:`~pipeline.logio.serialize.OutTopic`, CDR payloads), each topic's schema
encoding (``ros2msg`` default, ``ros2idl``), MCAP metadata records and the output path.
Out: one MCAP file, profile ``ros2``, zstd chunks with CRCs, message and chunk indexes,
statistics and summary (``mcap.writer.Writer``), written under a temporary name and renamed
when complete (:func:`pipeline.fileio.outputs.atomic_file`), with the metadata record
``swaylab_output`` that marks it as an export (:data:`EXPORT`). Ties in log time keep the topic
order given, then message order, so identical input gives byte-identical output.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from mcap.exceptions import McapError
from mcap.writer import CompressionType, Writer

from pipeline import __version__
from pipeline.export.errors import ExportWriteError
from pipeline.fileio.markers import mcap_marker
from pipeline.fileio.outputs import atomic_file
from pipeline.logio.serialize import OutTopic, write_order

LIBRARY = f"swaylab {__version__} export"
EXPORT = "export"
"""The output marker of an export (a metadata record ``swaylab_output``, :mod:`pipeline.fileio.
markers`): ``--overwrite`` replaces only an MCAP carrying it, never a field log."""


def write_mcap(path: Path, topics: Sequence[OutTopic], *,
               schema_encoding: Mapping[str, str] | None = None,
               metadata: Mapping[str, Mapping[str, str]] | None = None,
               chunk_size: int = 1 << 20) -> Path:
    """Write ``topics`` to ``path`` (see the module docstring); return the path.

    ``schema_encoding`` maps a topic to its definition's encoding (default ``ros2msg``);
    ``metadata`` maps a record name to its string key/values. Check ``path`` first with
    :func:`pipeline.fileio.outputs.check_output_file`.

    Raises:
        ExportWriteError: the MCAP library or the file system failed.
    """
    encodings = dict(schema_encoding or {})
    try:
        with atomic_file(path) as tmp, tmp.open("wb") as stream:
            writer = Writer(stream, chunk_size=chunk_size, compression=CompressionType.ZSTD,
                            enable_crcs=True, enable_data_crcs=True)
            writer.start(profile="ros2", library=LIBRARY)
            schema_ids: dict[tuple[str, str, str], int] = {}
            channels: list[int] = []
            for t in topics:
                enc = encodings.get(t.topic, "ros2msg")
                key = (t.msgtype, enc, t.msgdef)
                if key not in schema_ids:
                    schema_ids[key] = writer.register_schema(name=t.msgtype, encoding=enc,
                                                             data=t.msgdef.encode())
                channels.append(writer.register_channel(
                    topic=t.topic, message_encoding="cdr", schema_id=schema_ids[key]))
            topic_idx, msg_idx = write_order(list(topics))
            for k, i in zip(topic_idx.tolist(), msg_idx.tolist(), strict=True):
                t = topics[k]
                log = int(t.log_time_ns[i])
                writer.add_message(channels[k], log_time=log, data=t.payloads[i],
                                   publish_time=log, sequence=i)
            for name, values in (metadata or {}).items():
                writer.add_metadata(name, dict(values))
            writer.add_metadata(*mcap_marker(EXPORT))
            writer.finish()
    except McapError as err:
        raise ExportWriteError(f"{path}: writing the MCAP failed ({err})") from err
    return path
