"""Where the shipped sample logs are: the defaults of ``swaylab run`` without log arguments.

In: nothing, or the robot of the run. Out: :class:`SampleLogs`, the calibration run and the
reference and sway walks of that robot: ATHLETE's in ``sample_logs/``, the shipped
quadruped's in ``sample_logs/quadruped/`` (a shipped robot's logs in the folder named after it,
:data:`pipeline.robot.shipped.SHIPPED_ROBOTS`; a robot that ships none has no sample logs).
A non-editable ``pip install .`` does not copy ``sample_logs/`` into site-packages, so the
folder is looked for, in order:

1. ``$SWAYLAB_SAMPLE_LOGS`` when set (a folder holding ATHLETE's three logs and the other
   robots' folders; then only it);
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
from typing import Any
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


def robot_folder(robot: Any = None) -> str | None:
    """The sub-folder of ``sample_logs/`` holding ``robot``'s logs: ``""`` for ATHLETE (the
    default, also for ``robot`` None), the shipped robot's name for another shipped robot,
    None for a robot that ships no sample logs."""
    if robot is None or robot.is_default:
        return ""
    from pipeline.robot.shipped import shipped_robot_name  # only now: it loads the robot model

    name = shipped_robot_name(robot)
    return None if name is None or name == "athlete" else name


def find_sample_logs(robot: Any = None) -> SampleLogs:
    """The first folder of :func:`candidates` holding all three logs of ``robot`` (default
    ATHLETE; :func:`robot_folder`).

    Raises:
        SampleLogsNotFoundError: ``robot`` ships no sample logs, or none of the folders holds
            them (the message says where it looked and what to pass instead).
    """
    sub = robot_folder(robot)
    if sub is None:
        raise SampleLogsNotFoundError(
            f"swaylab ships no sample logs of {robot.name} (only of the shipped robots); pass "
            "its logs: --calibration LOG (or --springs FILE) and --reference LOG and/or "
            "--sway LOG")
    tried = [folder / sub if sub else folder for folder in candidates()]
    for folder in tried:
        if _complete(folder):
            f = folder.resolve()
            return SampleLogs(f, *(f / FILES[k] for k in ("calibration", "reference", "sway")))
    names = ", ".join(f"{sub}/{n}" if sub else n for n in FILES.values())
    env = os.environ.get(ENV)
    if env:
        raise SampleLogsNotFoundError(
            f"{ENV}={env} does not hold {names}; point it at the sample_logs folder of a "
            "swaylab source tree")
    raise SampleLogsNotFoundError(
        f"the sample logs ({names}) are not beside this swaylab "
        f"(looked in {'; '.join(str(p) for p in tried)}); install swaylab from its source "
        f"tree (pip install .), set {ENV}, or pass --calibration, --reference and --sway")
