"""Where the shipped sample logs are: the defaults of ``swaylab run`` without log arguments.

In: nothing (or an explicit folder). Out: :class:`SampleLogs`, the calibration run and the
reference and sway walks. A non-editable ``pip install .`` does not copy ``sample_logs/`` into
site-packages, so the folder is looked for, in order:

1. ``$SWAYLAB_SAMPLE_LOGS`` when set (a folder holding the three logs; then only it);
2. beside the imported package (a source checkout or an editable install:
   ``<source tree>/sample_logs``);
3. the source tree pip installed from, as recorded in the installed distribution's
   ``direct_url.json`` (PEP 610: ``pip install .`` records ``file://<source tree>``).

A wheel installed from an index records no source tree: then the error says to pass the logs
(``--calibration``, ``--reference``, ``--sway``) or set ``SWAYLAB_SAMPLE_LOGS``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from urllib.parse import unquote, urlparse

from pipeline.job.errors import SampleLogsNotFoundError

FILES = {"calibration": "calibration.mcap", "reference": "walk_reference.mcap",
         "sway": "walk_sway.mcap"}
ENV = "SWAYLAB_SAMPLE_LOGS"
DIST = "swaylab"


@dataclass(frozen=True)
class SampleLogs:
    """The three default logs (absolute paths) and the folder they were found in."""

    folder: Path
    calibration: Path
    reference: Path
    sway: Path


def _complete(folder: Path) -> bool:
    return all((folder / name).is_file() for name in FILES.values())


def installed_source_tree(dist: str = DIST) -> Path | None:
    """The local folder ``dist`` was pip-installed from (PEP 610 ``direct_url.json``), or
    None (installed from an index, or metadata missing)."""
    try:
        text = metadata.distribution(dist).read_text("direct_url.json")
    except metadata.PackageNotFoundError:
        return None
    if not text:
        return None
    try:
        url = json.loads(text).get("url", "")
    except (ValueError, AttributeError):
        return None
    parsed = urlparse(url)
    if parsed.scheme != "file":
        return None
    return Path(unquote(parsed.path))


def candidates() -> list[Path]:
    """The folders searched, in order (module docstring)."""
    env = os.environ.get(ENV)
    if env:
        return [Path(env)]  # an explicit choice: nothing else is searched
    out = []
    out.append(Path(__file__).resolve().parents[2] / "sample_logs")
    src = installed_source_tree()
    if src is not None:
        out.append(src / "sample_logs")
    return out


def find_sample_logs() -> SampleLogs:
    """The first folder of :func:`candidates` holding all three logs."""
    tried = candidates()
    for folder in tried:
        if _complete(folder):
            f = folder.resolve()
            return SampleLogs(f, *(f / FILES[k] for k in ("calibration", "reference", "sway")))
    env = os.environ.get(ENV)
    if env:
        raise SampleLogsNotFoundError(
            f"{ENV}={env} does not hold {', '.join(FILES.values())}; point it at the "
            "sample_logs folder of a swaylab source tree")
    raise SampleLogsNotFoundError(
        f"the sample logs ({', '.join(FILES.values())}) are not beside this swaylab "
        f"(looked in {'; '.join(str(p) for p in tried)}); install swaylab from its source "
        f"tree (pip install .), set {ENV}, or pass --calibration, --reference and --sway")
