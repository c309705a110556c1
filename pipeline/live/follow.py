"""Tail a log that a recorder is writing: complete MCAP records as they appear.

In: the path of an MCAP file, of a ROS 2 bag directory with MCAP storage (``metadata.yaml``
may not exist until the recorder stops: the storage files are read, the metadata only
checked with ``yaml.safe_load`` when present), or, for ``--follow-dir``, of a directory in
which a recorder starts new logs. Out: per :meth:`LogFollower.poll`, the Schema, Channel and
Message records (``mcap.records``) completed since the last poll, in file order.

How: the bytes appended since the last poll are read; the top-level records whose whole body
is present (an MCAP record is an opcode byte, a u64 length and the body, the spec's framing)
are handed to the ``mcap`` library's :class:`~mcap.stream_reader.StreamReader` (CRCs checked,
chunks decompressed and broken up there); an unfinished chunk or a record cut at the end of
the file stays in the buffer until its remaining bytes arrive: it is waited for, not an
error. The footer (the recorder closed the file) marks the file finished.
A file whose inode changes or that shrinks was replaced under the watcher:
:class:`~pipeline.live.errors.LogReplacedError` (with ``--follow-dir`` the session follows
the new file instead, :func:`newest_log`).
"""

from __future__ import annotations

import os
import re
import struct
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any

from pipeline.live.errors import LogReplacedError, NotFollowableError

MCAP_MAGIC = b"\x89MCAP0\r\n"
_OP_FOOTER = 0x02
_HEAD = struct.Struct("<BQ")
READ_MAX_BYTES = 8 * 2**20
"""Bytes read per poll at most (a long log already on disk is read over several polls, so
that the samples of one poll stay a few minutes' worth)."""


@dataclass
class NewRecords:
    """Records completed since the last poll: ``schemas``, ``channels`` and ``messages``
    (``mcap.records`` Schema, Channel, Message), in file order; ``grew``: bytes appended."""

    schemas: list[Any] = field(default_factory=list)
    channels: list[Any] = field(default_factory=list)
    messages: list[Any] = field(default_factory=list)
    grew: int = 0

    def extend(self, other: NewRecords) -> None:
        """Append ``other``'s records."""
        self.schemas += other.schemas
        self.channels += other.channels
        self.messages += other.messages
        self.grew += other.grew


def complete_prefix(buf: bytes) -> tuple[int, bool]:
    """(bytes of ``buf`` that hold whole top-level records, whether the footer and the
    closing magic are among them): the MCAP framing, opcode (u8) + length (u64) + body."""
    pos = 0
    while pos + _HEAD.size <= len(buf):
        op, length = _HEAD.unpack_from(buf, pos)
        end = pos + _HEAD.size + length
        if op == _OP_FOOTER:
            end += len(MCAP_MAGIC)
        if end > len(buf):
            break
        pos = end
        if op == _OP_FOOTER:
            return pos, True
    return pos, False


class McapFollower:
    """One growing MCAP file (module docstring). ``consumed``: bytes of whole records read
    (the magic included); ``finished``: its footer was read."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.consumed = 0
        self.finished = False
        self._buf = b""
        self._ino: int | None = None
        self._read = 0

    def _stat(self) -> os.stat_result:
        try:
            st = self.path.stat()
        except FileNotFoundError:
            raise LogReplacedError(f"{self.path} was removed while it was watched; restart "
                                   "swaylab watch on the recorder's new file (or watch its "
                                   "directory with --follow-dir)") from None
        if self._ino is not None and st.st_ino != self._ino:
            raise LogReplacedError(f"{self.path} was replaced by another file while it was "
                                   "watched (its inode changed); restart swaylab watch on it, or "
                                   "watch its directory with --follow-dir")
        if st.st_size < self._read:
            raise LogReplacedError(f"{self.path} shrank from {self._read} to {st.st_size} bytes "
                                   "while it was watched: the file was replaced or truncated; "
                                   "restart swaylab watch on it")
        self._ino = st.st_ino
        return st

    def poll(self) -> NewRecords:
        """The records completed since the last poll (module docstring)."""
        from mcap.exceptions import EndOfFile, McapError
        from mcap.records import Channel, Message, Schema
        from mcap.stream_reader import StreamReader

        out = NewRecords()
        if self.finished:
            return out
        st = self._stat()
        if st.st_size > self._read:
            with self.path.open("rb") as fh:
                fh.seek(self._read)
                data = fh.read(min(st.st_size - self._read, READ_MAX_BYTES))
            self._read += len(data)
            self._buf += data
            out.grew = len(data)
        if self.consumed == 0:
            if len(self._buf) < len(MCAP_MAGIC):
                return out
            if not self._buf.startswith(MCAP_MAGIC):
                raise NotFollowableError(
                    f"{self.path}: not an MCAP file (it starts with {self._buf[:8]!r}); "
                    "swaylab watch follows MCAP files and ROS 2 bags recorded with the mcap "
                    "storage (ros2 bag record -s mcap)")
            self._buf = self._buf[len(MCAP_MAGIC):]
            self.consumed = len(MCAP_MAGIC)
        n, self.finished = complete_prefix(self._buf)
        if n == 0:
            return out
        whole, self._buf = self._buf[:n], self._buf[n:]
        self.consumed += n
        reader = StreamReader(BytesIO(whole), skip_magic=True, validate_crcs=True)
        try:
            for rec in reader.records:
                if isinstance(rec, Message):
                    out.messages.append(rec)
                elif isinstance(rec, Channel):
                    out.channels.append(rec)
                elif isinstance(rec, Schema):
                    out.schemas.append(rec)
        except EndOfFile:
            pass  # the reader reads on to a footer: the end of the whole records given
        except (McapError, ValueError, struct.error, EOFError) as err:
            raise NotFollowableError(
                f"{self.path}: damaged MCAP record before byte {self.consumed} "
                f"({type(err).__name__}: {err}); the recorder wrote a broken file") from err
        return out


def _natural(path: Path) -> list[Any]:
    """Sort key: ``bag_10.mcap`` after ``bag_9.mcap`` (the rosbag2 split numbering)."""
    return [int(s) if s.isdigit() else s for s in re.split(r"(\d+)", path.name)]


def bag_storage_files(directory: Path) -> list[Path]:
    """The MCAP storage files of a ROS 2 bag directory, in split order (none yet: []).

    ``metadata.yaml``, when the recorder has written it, is read with ``yaml.safe_load``
    only to refuse a sqlite3 bag, which cannot be followed while it is written."""
    meta = directory / "metadata.yaml"
    if meta.is_file():
        import yaml

        try:
            info = yaml.safe_load(meta.read_text(encoding="utf-8")) or {}
        except (OSError, UnicodeDecodeError, yaml.YAMLError):
            info = {}  # being written: the storage files decide
        bag = info.get("rosbag2_bagfile_information", {}) if isinstance(info, dict) else {}
        kind = str(bag.get("storage_identifier", "mcap")) if isinstance(bag, dict) else "mcap"
        if kind != "mcap":
            raise NotFollowableError(
                f"{directory}: a ROS 2 bag with {kind} storage cannot be followed while it is "
                "recorded; record with the mcap storage (ros2 bag record -s mcap) or estimate "
                "the finished bag with swaylab estimate")
    if any(directory.glob("*.db3")) and not any(directory.glob("*.mcap")):
        raise NotFollowableError(
            f"{directory}: a ROS 2 bag with sqlite3 storage (.db3) cannot be followed while it "
            "is recorded; record with the mcap storage (ros2 bag record -s mcap)")
    return sorted((p for p in directory.glob("*.mcap") if p.is_file()), key=_natural)


class LogFollower:
    """A log being recorded: an MCAP file, or a ROS 2 bag directory whose storage files are
    followed in split order (the next one once it appears). ``followers``: one
    :class:`McapFollower` per storage file started so far."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.followers: list[McapFollower] = []
        if path.is_dir():
            bag_storage_files(path)  # a sqlite3 bag is refused at once
        else:
            self.followers.append(McapFollower(path))

    @property
    def finished(self) -> bool:
        """The recorder closed the log (the footer of its last storage file was read and,
        for a bag, no later split exists)."""
        if not self.followers or not self.followers[-1].finished:
            return False
        if not self.path.is_dir():
            return True
        return len(bag_storage_files(self.path)) == len(self.followers)

    def poll(self) -> NewRecords:
        """Records completed since the last poll, over the storage files in order."""
        out = NewRecords()
        if self.path.is_dir():
            files = bag_storage_files(self.path)
            self.followers += [McapFollower(f) for f in files[len(self.followers):]]
        for fol in self.followers:
            if not fol.finished:
                out.extend(fol.poll())
        return out


def newest_log(directory: Path) -> Path | None:
    """The log in ``directory`` a recorder most recently started (``--follow-dir``): the
    newest ``.mcap`` file or ROS 2 bag directory holding one, by modification time of its
    newest storage file (ties: the later name); None when there is none yet."""
    best: tuple[float, list[Any], Path] | None = None
    for entry in directory.iterdir():
        if entry.is_file() and entry.suffix == ".mcap":
            files = [entry]
        elif entry.is_dir():
            files = [p for p in entry.glob("*.mcap") if p.is_file()]
        else:
            continue
        try:
            when = max(f.stat().st_mtime for f in files) if files else None
        except OSError:
            continue  # removed while listed
        if when is None:
            continue
        key = (when, _natural(entry), entry)
        if best is None or key[:2] > best[:2]:
            best = key
    return None if best is None else best[2]
