"""Detect a log's format from its content (magic bytes, metadata.yaml), not its extension.

In: a path. Out: a :class:`DetectedLog` (format name and the storage files to open).

Formats: ``mcap`` (a file starting with the MCAP magic, any profile), ``ros1`` (a file starting
with ``#ROSBAG V2.0``), ``ros2-sqlite3`` / ``ros2-mcap`` (a directory with ``metadata.yaml``,
or without one but holding ``.db3`` / ``.mcap`` files, recognised by their magic; a bag whose
metadata says ``compression_mode: FILE`` holds zstd-compressed storage files, named by its
``storage_identifier``). Anything else at the path (a FIFO, a device, a symbolic-link loop, a
storage file that is neither SQLite nor MCAP) is refused with what it is.
"""

from __future__ import annotations

import errno
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipeline.fileio.inputs import special_file_kind
from pipeline.ingest.errors import LogNotFoundError, UnknownFormatError, UnreadableLogError, brief

MCAP_MAGIC = b"\x89MCAP0\r\n"
ROS1_MAGIC = b"#ROSBAG V2.0\n"
SQLITE_MAGIC = b"SQLite format 3\x00"


@dataclass(frozen=True)
class DetectedLog:
    """Attributes: path (as given), fmt, files (storage files, in order), metadata (yaml)."""

    path: Path
    fmt: str
    files: tuple[Path, ...]
    metadata: dict[str, Any] | None = None

    @property
    def file_compressed(self) -> bool:
        """A ROS 2 bag whose storage files are compressed whole (``compression_mode: FILE``);
        only rosbags' reader opens those (it decompresses them to a temporary directory)."""
        mode = (self.metadata or {}).get("compression_mode", "")
        return str(mode).upper() == "FILE"


def _magic(path: Path) -> bytes:
    try:
        with path.open("rb") as f:
            return f.read(16)
    except OSError as err:
        raise UnreadableLogError(f"{path}: cannot open ({err.strerror})", path=path) from err


def _file_format(path: Path) -> str | None:
    head = _magic(path)
    if head.startswith(MCAP_MAGIC):
        return "mcap"
    if head.startswith(ROS1_MAGIC):
        return "ros1"
    if head.startswith(SQLITE_MAGIC):
        return "sqlite3"
    return None


def _read_metadata(path: Path) -> dict[str, Any]:
    import yaml  # only ROS 2 bag directories need it

    meta = path / "metadata.yaml"
    try:
        data = yaml.safe_load(meta.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        raise UnreadableLogError(
            f"{meta}: unreadable rosbag2 metadata ({brief(err)}); restore it or run "
            "`ros2 bag reindex`", path=path) from err
    info = data.get("rosbag2_bagfile_information") if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise UnreadableLogError(
            f"{meta}: no rosbag2_bagfile_information; not a rosbag2 metadata file", path=path)
    return info


def _check_node(p: Path) -> None:
    """Refuse a path that is not a regular file or directory, saying what it is."""
    try:
        mode = p.stat().st_mode
    except OSError as err:
        if err.errno == errno.ELOOP:
            raise UnreadableLogError(f"{p}: a loop of symbolic links; point it at the log",
                                     path=p) from err
        if p.is_symlink():
            target = os.readlink(p)
            raise LogNotFoundError(f"{p}: a symbolic link to {target}, which does not exist; "
                                   "check the log path", path=p) from err
        if err.errno in (errno.ENOENT, errno.ENOTDIR):
            raise LogNotFoundError(f"{p}: no such file or directory; check the log path",
                                   path=p) from err
        raise UnreadableLogError(f"{p}: cannot open ({err.strerror})", path=p) from err
    what = special_file_kind(mode)
    if what is None:
        return
    raise UnknownFormatError(f"{p}: {what}, not a log file; give an MCAP file, ROS 1 bag or "
                             "ROS 2 bag directory", path=p)


def detect(path: str | Path) -> DetectedLog:
    """Detect the format of the log at ``path``.

    Raises:
        LogNotFoundError: nothing at ``path``.
        UnknownFormatError: not a log format swaylab reads.
        UnreadableLogError: a ROS 2 directory whose metadata cannot be read.
    """
    p = Path(path)
    _check_node(p)
    if p.is_file():
        fmt = _file_format(p)
        if fmt in ("mcap", "ros1"):
            return DetectedLog(p, fmt, (p,))
        if fmt == "sqlite3":
            raise UnknownFormatError(
                f"{p}: a bare rosbag2 .db3 file; pass the bag directory that holds it and its "
                "metadata.yaml", path=p)
        raise UnknownFormatError(
            f"{p}: not an MCAP file, ROS 1 bag or ROS 2 bag directory (content starts with "
            f"{_magic(p)[:8]!r}); give a log recorded by ros2 bag / rosbag / mcap", path=p)
    info: dict[str, Any] | None = None
    if (p / "metadata.yaml").is_file():
        info = _read_metadata(p)
        rel = info.get("relative_file_paths") or []
        files = tuple(p / str(f) for f in rel if (p / str(f)).is_file())
        missing = [str(f) for f in rel if not (p / str(f)).is_file()]
        if missing:
            raise UnreadableLogError(
                f"{p}: metadata.yaml lists storage files that are missing: {missing}", path=p)
        if str(info.get("compression_mode", "")).upper() == "FILE":
            kind = str(info.get("storage_identifier", ""))
            if kind not in ("sqlite3", "mcap"):
                raise UnknownFormatError(
                    f"{p}: metadata.yaml names storage {kind!r}; swaylab reads sqlite3 and "
                    "mcap bags", path=p)
            return DetectedLog(p, f"ros2-{kind}", files, info)
        unknown = [f.name for f in files if _file_format(f) not in ("mcap", "sqlite3")]
        if unknown:
            raise UnreadableLogError(
                f"{p}: storage file(s) {unknown} listed in metadata.yaml are neither SQLite "
                "databases nor MCAP files (damaged or overwritten); restore them from the "
                "recording", path=p)
    else:
        files = tuple(sorted(f for f in p.iterdir() if f.is_file()))
    kinds = {f: _file_format(f) for f in files}
    storage = {k for k in kinds.values() if k in ("mcap", "sqlite3")}
    if not storage:
        raise UnknownFormatError(
            f"{p}: a directory with no .db3 or .mcap storage file; give a ROS 2 bag directory",
            path=p)
    if len(storage) > 1:
        raise UnknownFormatError(f"{p}: mixes sqlite3 and mcap storage files", path=p)
    kind = storage.pop()
    used = tuple(f for f, k in kinds.items() if k == kind)
    if kind == "sqlite3" and info is None:
        raise UnknownFormatError(
            f"{p}: sqlite3 storage without metadata.yaml; run `ros2 bag reindex {p}`", path=p)
    return DetectedLog(p, f"ros2-{kind}", used, info)
