"""Output markers: how swaylab recognises a file or directory it wrote itself.

In: the name of an output (``what``: ``"springs"``, ``"telemetry"``, ``"export"``, ``"truth"``)
when writing; an existing path and its format when checking. Out: the marker to put into the
file (a line, a key, an entry, a record), or the ``what`` read back from an existing one (None
when there is none). ``--overwrite`` replaces only what carries the marker of the same output
(:func:`pipeline.fileio.outputs.check_output_file`); being valid UTF-8, a valid MCAP or a valid
Parquet file is not enough.

Where the marker lives, per format (readers of each format ignore it):

* TOML and text: the first line, a comment ``# swaylab-output: WHAT (swaylab VERSION)``;
* JSON: the top-level key ``"swaylab_output": "WHAT"``;
* HTML: ``<meta name="generator" content="swaylab VERSION">`` within the first 4 KiB;
* MCAP: a metadata record named ``swaylab_output`` with ``{"what": WHAT, ...}`` (looked up in
  the summary's metadata index, so a large foreign MCAP is not scanned);
* Parquet: the key-value metadata ``swaylab_output = WHAT`` (footer only);
* NPZ: an entry ``swaylab_output`` holding the string WHAT;
* CSV, SVG, PNG, PDF carry none: a spreadsheet would show a comment line as data. Inside an
  output directory they are listed by the directory's marker; ingest's stand-alone CSV is named,
  with its size and modification time, by its JSON sidecar.

Directory marker: ``DIR/.swaylab-output.json`` = ``{"command", "settings", "files", "dirs"}``,
the files and directories (POSIX paths relative to DIR) swaylab wrote there.
:func:`foreign_entries` lists what a directory holds beyond them.
"""

from __future__ import annotations

import contextlib
import json
import re
import zipfile
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

MARKER_KEY = "swaylab_output"
"""JSON key, NPZ entry, Parquet key and MCAP metadata record name of a file marker."""

MARKER_NAME = ".swaylab-output.json"
"""File inside every directory a swaylab command writes: the command and what it wrote."""

_LINE = re.compile(rb"^# swaylab-output: ([A-Za-z0-9_.-]+)")
_HTML = re.compile(rb"<meta name=\"generator\" content=\"swaylab[ \"]")
TEMP_NAME = re.compile(r"^\..+\.(tmp|old|probe)$")
"""A swaylab temporary (``.NAME.XXXX.tmp``): left only by a killed run, never the user's."""

MAX_JSON_BYTES = 512 * 1024 * 1024
"""A JSON file larger than this is not read to look for the marker (not an earlier output)."""


def _version() -> str:
    from pipeline import __version__

    return __version__


def marker_line(what: str) -> str:
    """The first line of a TOML or text output (a comment, with its newline)."""
    return f"# swaylab-output: {what} (swaylab {_version()})\n"


def json_marker(what: str) -> dict[str, str]:
    """The key to add at the top level of a JSON output."""
    return {MARKER_KEY: what}


def parquet_marker(what: str) -> dict[bytes, bytes]:
    """The key-value metadata to add to a Parquet output."""
    return {MARKER_KEY.encode(): what.encode()}


def npz_marker(what: str) -> dict[str, Any]:
    """The entry to add to an NPZ output (a 0-d unicode array; no pickle)."""
    import numpy as np

    return {MARKER_KEY: np.array(what)}


def mcap_marker(what: str) -> tuple[str, dict[str, str]]:
    """The metadata record (name, key/values) to add to an MCAP output."""
    return MARKER_KEY, {"what": what, "swaylab_version": _version()}


def _head(path: Path, n: int) -> bytes:
    try:
        with path.open("rb") as f:
            return f.read(n)
    except OSError:
        return b""


def _text_what(path: Path) -> str | None:
    m = _LINE.match(_head(path, 256))
    return m.group(1).decode() if m else None


def _json_what(path: Path) -> str | None:
    try:
        if path.stat().st_size > MAX_JSON_BYTES:
            return None
        doc = json.loads(path.read_bytes())
    except (OSError, ValueError):
        return None
    value = doc.get(MARKER_KEY) if isinstance(doc, dict) else None
    return value if isinstance(value, str) else None


def _html_what(path: Path) -> str | None:
    return "report" if _HTML.search(_head(path, 4096)) else None


def _mcap_what(path: Path) -> str | None:
    from mcap.reader import make_reader

    try:
        with path.open("rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None:
                return None
            for index in summary.metadata_indexes:
                if index.name == MARKER_KEY:
                    for record in reader.iter_metadata():
                        if record.name == MARKER_KEY:
                            return record.metadata.get("what")
    except Exception:  # any damage: not a readable earlier output
        return None
    return None


def _parquet_what(path: Path) -> str | None:
    try:
        import pyarrow.parquet as pq

        meta = pq.read_metadata(path).metadata or {}
    except Exception:  # not a Parquet file, or a damaged one
        return None
    value = meta.get(MARKER_KEY.encode())
    return value.decode("utf-8", "replace") if value is not None else None


def _npz_what(path: Path) -> str | None:
    try:
        with zipfile.ZipFile(path) as z:
            if f"{MARKER_KEY}.npy" not in z.namelist():
                return None
            import numpy as np

            with z.open(f"{MARKER_KEY}.npy") as f:
                value = np.lib.format.read_array(f, allow_pickle=False)
    except Exception:  # not a zip, a damaged entry, a pickled object
        return None
    return str(value) if value.ndim == 0 and value.dtype.kind == "U" else None


MarkerReader = Callable[[Path], str | None]
_READERS: dict[str, MarkerReader] = {
    "toml": _text_what, "text": _text_what, "json": _json_what, "html": _html_what,
    "mcap": _mcap_what, "parquet": _parquet_what, "npz": _npz_what,
}


def register_marker_reader(kind: str, reader: MarkerReader) -> None:
    """Add an output kind: ``reader(path)`` returns the ``what`` of an existing output or None."""
    _READERS[kind] = reader


def file_marker(path: Path, kind: str) -> str | None:
    """The ``what`` of the marker in the existing file ``path`` of format ``kind`` (None: none,
    or a kind that carries no marker: such a file is never an earlier output)."""
    reader = _READERS.get(kind)
    if reader is None or not path.is_file():
        return None
    return reader(path)


def read_dir_marker(directory: Path) -> dict[str, Any] | None:
    """The marker of a swaylab output directory, or None if it has none (or it is unreadable)."""
    try:
        data = json.loads((directory / MARKER_NAME).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def dir_listing(directory: Path) -> tuple[list[str], list[str]]:
    """(files, dirs) under ``directory`` as sorted POSIX relative paths, the marker left out.
    A symbolic link counts as a file (never followed)."""
    files: list[str] = []
    dirs: list[str] = []
    for entry in sorted(directory.rglob("*")):
        rel = entry.relative_to(directory).as_posix()
        if rel == MARKER_NAME:
            continue
        if entry.is_dir() and not entry.is_symlink():
            dirs.append(rel)
        else:
            files.append(rel)
    return files, dirs


def dir_marker_text(command: str, settings: Mapping[str, Any], directory: Path) -> str:
    """The marker of ``directory`` (complete, about to be presented): what it holds now."""
    files, dirs = dir_listing(directory)
    doc = {"command": command, "settings": dict(settings), "files": files, "dirs": dirs}
    return json.dumps(doc, indent=1, sort_keys=True) + "\n"


def listed(marker: Mapping[str, Any]) -> set[str] | None:
    """The files and directories a marker says swaylab wrote (None: a marker of a version that
    did not list them)."""
    files, dirs = marker.get("files"), marker.get("dirs", [])
    if not isinstance(files, list) or not isinstance(dirs, list):
        return None
    return {str(f) for f in files} | {str(d) for d in dirs}


def foreign_entries(directory: Path, known: Iterable[str], *,
                    own: Callable[[Path], bool] | None = None) -> list[str]:
    """What ``directory`` holds that is not in ``known`` (relative POSIX paths), nor a swaylab
    temporary, nor (``own``) a sub-directory some other marker vouches for. A foreign
    directory is named once (``mysub/``), not file by file."""
    names = set(known)
    out: list[str] = []

    def walk(d: Path) -> None:
        for entry in sorted(d.iterdir()):
            rel = entry.relative_to(directory).as_posix()
            if rel == MARKER_NAME or TEMP_NAME.match(entry.name):
                continue
            real_dir = entry.is_dir() and not entry.is_symlink()
            if rel not in names:
                if not (real_dir and own is not None and own(entry)):
                    out.append(rel + "/" if real_dir else rel)
            elif real_dir:
                walk(entry)

    with contextlib.suppress(OSError):
        walk(directory)
    return out


def named(entries: list[str], limit: int = 5) -> str:
    """``entries`` as text for a one-line message (the first ``limit``, then how many more)."""
    text = ", ".join(entries[:limit])
    return text + (f" and {len(entries) - limit} more" if len(entries) > limit else "")
