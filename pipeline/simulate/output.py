"""Writing one simulated run: the log plus its truth sidecar, all-or-nothing.

In: a :class:`~pipeline.simulate.run.Simulation`, an output path and a log format
(``mcap``, ``ros1``, ``ros2``; also ``ros2-mcap``). Out: the log (via
:func:`pipeline.logio.write.write_log`) and ``NAME.truth.npz`` / ``NAME.truth.json``.

Order: refuse existing outputs unless ``overwrite``; stage both sidecar files under temporary
names in the target directory (this fails early on an unwritable directory); write the log
(atomic in logio); rename the sidecar into place. Any failure removes the staged files (and a
newly written log whose sidecar cannot be installed), so nothing half-written is left behind.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from pipeline.logio.errors import LogExistsError, LogWriteError
from pipeline.logio.write import FORMATS, write_log
from pipeline.simulate.errors import SidecarError, SimulationConfigError
from pipeline.simulate.run import Simulation
from pipeline.simulate.truth import StagedSidecar, sidecar_paths


def check_writable(path: str | os.PathLike[str]) -> None:
    """Raise LogWriteError unless a file can be created next to ``path`` (probe and remove)."""
    target = Path(path)
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise LogWriteError(f"{target}: directory {parent} does not exist; create it first")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".probe", dir=parent)
    except OSError as err:
        raise LogWriteError(f"{target}: cannot write in {parent} ({err.strerror or err})"
                            ) from err
    os.close(fd)
    os.unlink(probe)


def write_simulation(sim: Simulation, path: str | os.PathLike[str], fmt: str, *,
                     overwrite: bool = False) -> tuple[Path, Path, Path]:
    """Write the log and its sidecar; returns (log, truth.npz, truth.json) paths."""
    if fmt not in FORMATS:
        raise SimulationConfigError(f"unknown log format {fmt!r}; use one of {FORMATS}")
    target = Path(path)
    check_writable(target)
    if not overwrite:
        for p in (target, *sidecar_paths(target)):
            if p.exists() or p.is_symlink():
                raise LogExistsError(f"{p} exists; pass --force to replace it or choose a new "
                                     "output path")
    meta = dict(sim.meta)
    meta["format"] = fmt
    meta["log_name"] = target.name
    staged = StagedSidecar(sim.truth, meta, target, overwrite=overwrite)
    try:
        log = write_log(sim.streams, target, fmt, overwrite=overwrite)
    except BaseException:
        staged.discard()
        raise
    try:
        npz, js = staged.commit()
    except SidecarError:
        if not overwrite and log.is_dir():  # a new log without its truth is half a result
            shutil.rmtree(log, ignore_errors=True)
        elif not overwrite:
            log.unlink(missing_ok=True)
        raise
    return log, npz, js


__all__ = ["SidecarError", "write_simulation"]
