"""Writing one simulated run: the log plus its truth sidecar, all-or-nothing.

In: a :class:`~pipeline.simulate.run.Simulation`, an output path and a log format
(``mcap``, ``ros1``, ``ros2``; also ``ros2-mcap``). Out: the log (via
:func:`pipeline.logio.write.write_log`) and ``NAME.truth.npz`` / ``NAME.truth.json``.

Order: check all three outputs before any work (:func:`check_outputs`, the shared policy of
:mod:`pipeline.fileio.outputs`: an existing path is replaced only with ``overwrite`` and only
when it is an earlier output of this simulator: the log, its ``.truth.npz`` and its
``.truth.json`` only when that truth sidecar names the log (any log format; never a field log
that happens to share the name, never another directory); stage both sidecar files under
temporary names in the target directory; write the log (atomic in logio); rename the sidecar
into place. Any failure (SIGTERM too) removes the staged files (and a newly written log whose
sidecar cannot be installed), so nothing half-written is left behind.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Iterable
from pathlib import Path

from pipeline.errors import OutputError
from pipeline.fileio.outputs import check_output_file
from pipeline.logio.errors import LogWriteError
from pipeline.logio.write import FORMATS, write_log
from pipeline.simulate.errors import SidecarError, SimulationConfigError
from pipeline.simulate.run import Simulation
from pipeline.simulate.truth import StagedSidecar, sidecar_paths

LOG_KINDS = {"mcap": "mcap", "ros1": "ros1", "ros2": "ros2", "ros2-mcap": "ros2"}
"""Log format -> output kind of :mod:`pipeline.fileio.outputs`."""


def simulated_here(log: Path) -> bool:
    """Whether ``log`` is a log this simulator wrote: its ``NAME.truth.json`` names it (the
    sidecar's ``log_name`` is simulate's output marker; the shipped sample logs and their
    sidecars stay byte for byte what the simulator writes)."""
    try:
        meta = json.loads(sidecar_paths(log)[1].read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(meta, dict) and meta.get("log_name") == log.name


def check_outputs(path: str | os.PathLike[str], fmt: str, *, overwrite: bool = False,
                  inputs: Iterable[str | os.PathLike[str]] = ()) -> tuple[Path, Path, Path]:
    """Check the log and both sidecar files before any work; returns their paths.

    Raises :class:`~pipeline.errors.OutputError` (see the module docstring) naming the file.
    """
    if fmt not in FORMATS:
        raise SimulationConfigError(f"unknown log format {fmt!r}; use one of {FORMATS}")
    target = Path(path)
    srcs = [Path(p) for p in inputs]

    def earlier(_p: Path) -> bool:  # the log and both sidecar files are one output
        return simulated_here(target)

    if overwrite and target.is_dir() and not simulated_here(target):
        raise OutputError(f"{target} is a directory that swaylab simulate did not write (no "
                          f"{sidecar_paths(target)[1].name} naming it); choose another output")
    check_output_file(target, kind=LOG_KINDS[fmt], overwrite=overwrite, inputs=srcs,
                      earlier=earlier)
    npz, js = sidecar_paths(target)
    check_output_file(npz, kind="npz", overwrite=overwrite, inputs=srcs, earlier=earlier)
    check_output_file(js, kind="json", overwrite=overwrite, inputs=srcs, earlier=earlier)
    probe_writable(target)
    return target, npz, js


def probe_writable(path: Path) -> None:
    """Raise LogWriteError unless a file can be created next to ``path`` (probe and remove;
    a permission check alone passes for root on read-only file systems such as /proc)."""
    parent = path.parent if str(path.parent) else Path(".")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{path.name[:200]}.", suffix=".probe",
                                     dir=parent)
    except OSError as err:
        raise LogWriteError(f"{path}: cannot write in {parent} ({err.strerror or err})"
                            ) from err
    os.close(fd)
    os.unlink(probe)


def write_simulation(sim: Simulation, path: str | os.PathLike[str], fmt: str, *,
                     overwrite: bool = False) -> tuple[Path, Path, Path]:
    """Write the log and its sidecar; returns (log, truth.npz, truth.json) paths."""
    if fmt not in FORMATS:
        raise SimulationConfigError(f"unknown log format {fmt!r}; use one of {FORMATS}")
    target, _npz, _js = check_outputs(path, fmt, overwrite=overwrite)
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


__all__ = ["SidecarError", "check_outputs", "simulated_here", "write_simulation"]
