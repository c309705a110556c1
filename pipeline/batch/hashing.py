"""Content hashes for resuming a batch: a log's bytes, and the settings of a run.

In: a log path (a file, or a ROS 2 bag directory) or a JSON-ready settings dict. Out: SHA-256
hex digests. A directory's hash covers each regular file's relative path and bytes, in sorted
order, so renaming, adding or changing any storage file changes it. Files are read in 1 MiB
blocks (a 10-minute log hashes in well under a second); nothing is modified.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

_BLOCK = 1 << 20


def _update_file(digest: Any, path: Path) -> None:
    with path.open("rb") as f:
        while block := f.read(_BLOCK):
            digest.update(block)


def content_hash(path: Path) -> str:
    """SHA-256 of the log at ``path`` (file bytes; for a directory, every file beneath it).

    Raises:
        OSError: the log cannot be read (the caller turns it into an error row).
    """
    digest = hashlib.sha256()
    if path.is_dir():
        for file in sorted(p for p in path.rglob("*") if p.is_file()):
            rel = file.relative_to(path).as_posix().encode("utf-8", "surrogateescape")
            digest.update(len(rel).to_bytes(8, "little") + rel)
            digest.update(file.stat().st_size.to_bytes(8, "little"))
            _update_file(digest, file)
    else:
        _update_file(digest, path)
    return digest.hexdigest()


def settings_hash(settings: dict[str, Any]) -> str:
    """SHA-256 of the canonical JSON of ``settings`` (sorted keys, no whitespace)."""
    text = json.dumps(settings, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()
