"""The ground-truth sidecar of a simulated log: ``NAME.truth.npz`` + ``NAME.truth.json``.

In: a :class:`Truth` (per-sample arrays on the joint-state clock) and a JSON-safe metadata
dict (springs, payload, seed, gait kind, moves with start/end times, noise config, torque
bias, timing, format). Out: the two files next to the log, written atomically and
deterministically, with the mode the umask gives (:mod:`pipeline.fileio.outputs`; temporaries
are removed on failure and on SIGTERM); :func:`read_truth` loads them back.

NAME is the log's file name without ``.mcap`` / ``.bag`` (a ROS 2 bag directory: its name).
``NAME.truth.npz`` holds exactly the arrays of docs/formats.md (float64 unless noted):
  t (N,) s, the joint-state header stamps; base_pose (N, 7) x y z qx qy qz qw of {R} in {W}
  after sag; q (N, J) rad; forces (N, L, 3) N, ground reaction in {W}; in_contact (N, L)
  bool; tau (N, J) N m, tau = tau_grav - J^T F at the truth pose; tau_ratio (N, J) |tau| /
  tau_max (J joints and L legs of the robot: 36 and 6 for ATHLETE).
Determinism: the npz is a zip written by :mod:`zipfile` with a fixed 1980-01-01 timestamp,
fixed member order and LZMA compression (``numpy.load`` reads it through :mod:`zipfile`;
LZMA stores float64 truth ~16 % smaller than deflate); the JSON has sorted keys and fixed
formatting.
"""

from __future__ import annotations

import io
import json
import os
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.fileio.outputs import discard_temp, finish_file, register_temp
from pipeline.simulate.errors import SidecarError

TRUTH_ARRAYS: tuple[str, ...] = ("t", "base_pose", "q", "forces", "in_contact", "tau",
                                 "tau_ratio")
_LOG_SUFFIXES = (".mcap", ".bag")
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


@dataclass(frozen=True, eq=False)
class Truth:
    """Per-sample ground truth, N joint-state samples, L legs, J joints (ATHLETE: 6, 36).

    t (N,) s on the joint-state clock (= header stamps); base_pose (N, 7) after sag;
    q (N, J) rad; forces (N, L, 3) N in {W}; in_contact (N, L) bool; tau (N, J) N m;
    tau_ratio (N, J).
    """

    t: np.ndarray
    base_pose: np.ndarray
    q: np.ndarray
    forces: np.ndarray
    in_contact: np.ndarray
    tau: np.ndarray
    tau_ratio: np.ndarray

    def __post_init__(self) -> None:
        n = np.asarray(self.t).shape[0]
        for name in TRUTH_ARRAYS:
            arr = np.asarray(getattr(self, name))
            if arr.shape[:1] != (n,):
                raise SidecarError(f"truth array {name} has {arr.shape[:1]} rows, t has {n}")

    def arrays(self) -> dict[str, np.ndarray]:
        """Name -> array, in the sidecar's order (in_contact as bool, the rest float64)."""
        out = {}
        for name in TRUTH_ARRAYS:
            dtype = bool if name == "in_contact" else np.float64
            out[name] = np.ascontiguousarray(getattr(self, name), dtype=dtype)
        return out


def sidecar_paths(log_path: str | os.PathLike[str]) -> tuple[Path, Path]:
    """(NAME.truth.npz, NAME.truth.json) next to ``log_path``."""
    p = Path(log_path)
    name = p.name[: -len(p.suffix)] if p.suffix in _LOG_SUFFIXES else p.name
    return p.with_name(f"{name}.truth.npz"), p.with_name(f"{name}.truth.json")


def npz_bytes(truth: Truth) -> bytes:
    """The deterministic bytes of ``NAME.truth.npz`` (loadable with ``numpy.load``)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, arr in truth.arrays().items():
            member = io.BytesIO()
            np.lib.format.write_array(member, arr, allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_LZMA
            info.external_attr = 0o644 << 16
            zf.writestr(info, member.getvalue())
    return buf.getvalue()


def json_bytes(meta: dict[str, Any]) -> bytes:
    """The deterministic bytes of ``NAME.truth.json`` (sorted keys, NaN refused)."""
    try:
        text = json.dumps(meta, sort_keys=True, indent=1, ensure_ascii=False, allow_nan=False)
    except (TypeError, ValueError) as err:
        raise SidecarError(f"truth metadata is not JSON-safe: {err}") from err
    return (text + "\n").encode("utf-8")


class StagedSidecar:
    """Both sidecar files written to temporary names in the target directory; :meth:`commit`
    renames them into place, :meth:`discard` removes them (use it on any failure)."""

    def __init__(self, truth: Truth, meta: dict[str, Any], log_path: str | os.PathLike[str],
                 overwrite: bool = False) -> None:
        self.targets = sidecar_paths(log_path)
        if not overwrite:
            for target in self.targets:
                if target.exists() or target.is_symlink():
                    raise SidecarError(f"{target} exists; pass --force (overwrite) or choose a "
                                       "new output path")
        self._temps: list[Path] = []
        try:
            for target, data in zip(self.targets, (npz_bytes(truth), json_bytes(meta)),
                                    strict=True):
                fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp",
                                           dir=target.parent)
                self._temps.append(Path(tmp))
                register_temp(Path(tmp))  # removed on SIGTERM too
                with os.fdopen(fd, "wb") as fh:
                    fh.write(data)
        except OSError as err:
            self.discard()
            raise SidecarError(f"cannot write the truth sidecar {self.targets[0]} "
                               f"({err.strerror or err})") from err

    def commit(self) -> tuple[Path, Path]:
        """Rename the staged files into place; returns (npz, json) paths."""
        try:
            for tmp, target in zip(self._temps, self.targets, strict=True):
                finish_file(tmp, target)  # the mode the umask gives, then rename
        except OSError as err:
            self.discard()
            raise SidecarError(f"cannot install the truth sidecar: {err}") from err
        self._temps = []
        return self.targets

    def discard(self) -> None:
        """Remove the staged files (idempotent)."""
        for tmp in self._temps:
            discard_temp(tmp)
        self._temps = []


def write_truth(truth: Truth, meta: dict[str, Any], log_path: str | os.PathLike[str], *,
                overwrite: bool = False) -> tuple[Path, Path]:
    """Write ``NAME.truth.npz`` and ``NAME.truth.json`` next to ``log_path``; returns them."""
    return StagedSidecar(truth, meta, log_path, overwrite).commit()


def read_truth(path: str | os.PathLike[str]) -> tuple[Truth, dict[str, Any]]:
    """Load a sidecar given the log path or either sidecar file."""
    p = Path(path)
    if p.name.endswith(".truth.npz") or p.name.endswith(".truth.json"):
        base = p.name.rsplit(".truth.", 1)[0]
        npz_path, json_path = p.with_name(f"{base}.truth.npz"), p.with_name(f"{base}.truth.json")
    else:
        npz_path, json_path = sidecar_paths(p)
    try:
        with np.load(npz_path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in TRUTH_ARRAYS}
        meta = json.loads(json_path.read_text(encoding="utf-8"))
    except (OSError, KeyError, ValueError) as err:
        raise SidecarError(f"cannot read the truth sidecar {npz_path}: {err}") from err
    return Truth(**arrays), meta
