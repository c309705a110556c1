"""Where the calibration sensors sit: the rig file (docs/formats.md: ``[corners]``, ``[tires]``).

In: a TOML file read with :mod:`tomllib`::

    [corners]                       # laser spot of corner k on the chassis, {R}, m
    corner_1 = [1.1908, 0.6875, -0.30]
    ...
    [tires]                         # optional: which tire-compression sensors to use
    tires = [1, 2, 3, 4, 5, 6]
    [limits]                        # optional: plausible readings, m
    corner_min_m = 0.05
    corner_max_m = 5.0
    tire_min_m = -0.005
    tire_max_m = 0.5

Out: a frozen :class:`Rig`. Without a ``--rig`` file, :func:`default_rig` gives the robot's
own: the rig file of its robot file's ``[defaults] rig``; else, for ATHLETE, our simulator's
corners (the hexagon vertex at leg k's azimuth, 1.375 m from the chassis centre, 0.30 m below
the hip-yaw plane; ``pipeline.simulate.sensors`` uses the same numbers); else none (another
robot without a rig file is calibrated in IMU-only mode).
A rig has exactly one corner per leg (``corner_1 .. corner_L``).
Every problem raises :class:`~calibration.errors.RigFileError` naming the file and the key.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from calibration.errors import RigFileError
from pipeline.robot.model import Robot, default_robot_file

DEFAULT_CORNER_RADIUS_M = 1.375
DEFAULT_CORNER_Z_M = -0.30
CORNER_RANGE_M = (0.05, 5.0)
"""Plausible corner-laser heights, m (a reading outside is a sensor fault)."""
TIRE_RANGE_M = (-0.005, 0.5)
"""Plausible tire compressions, m (slightly negative allowed: noise on an unloaded tire)."""

_KEY = re.compile(r"^corner_(\d+)$")


@dataclass(frozen=True, eq=False)
class Rig:
    """Calibration sensors.

    corner_ids : (C,) corner numbers k (matched with ``frame_id`` ``corner_k`` of the log).
    corners_base_m : (C, 3) laser spot of each corner on the chassis, {R}, m.
    tire_ids : tire numbers (1-based legs) whose compression sensors may be used.
    corner_range_m, tire_range_m : (min, max) plausible readings, m.
    source : the rig file, or "default" for the simulator's corners.
    """

    corner_ids: tuple[int, ...]
    corners_base_m: np.ndarray
    tire_ids: tuple[int, ...]
    corner_range_m: tuple[float, float] = CORNER_RANGE_M
    tire_range_m: tuple[float, float] = TIRE_RANGE_M
    source: str = "default"

    def corner_index(self, corner_id: int) -> int:
        """Row of ``corners_base_m`` for corner number ``corner_id``."""
        return self.corner_ids.index(corner_id)


def is_athlete(robot: Robot) -> bool:
    """Whether ``robot`` is the shipped ATHLETE (the default robot, or its robot file)."""
    if robot.is_default:
        return True
    if robot.robot_file is None:
        return False
    try:
        return Path(robot.robot_file).resolve() == default_robot_file().resolve()
    except OSError:
        return False


def default_rig(robot: Robot) -> Rig | None:
    """The robot's rig without a ``--rig`` file (module docstring): its ``[defaults] rig``
    file, ATHLETE's hexagon corners, or None (no rig: IMU-only calibration)."""
    if robot.default_rig_path is not None:
        return load_rig(robot.default_rig_path, robot)
    if is_athlete(robot):
        return hexagon_rig(robot)
    return None


def hexagon_rig(robot: Robot) -> Rig:
    """The simulator's ATHLETE corners: hexagon vertices at the hip azimuths (module
    docstring)."""
    pos = robot.placement_pos_m[:, 0]
    az = np.arctan2(pos[:, 1], pos[:, 0])
    corners = np.stack([DEFAULT_CORNER_RADIUS_M * np.cos(az),
                        DEFAULT_CORNER_RADIUS_M * np.sin(az),
                        np.full(az.shape, DEFAULT_CORNER_Z_M)], axis=1)
    ids = tuple(range(1, robot.n_legs + 1))
    return Rig(corner_ids=ids, corners_base_m=corners, tire_ids=ids)


def _point(path: Path, key: str, value: Any) -> np.ndarray:
    ok = isinstance(value, list) and len(value) == 3 and all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    if not ok or not all(math.isfinite(float(v)) for v in value):
        raise RigFileError(f"rig file {path}: [corners] {key} must be three finite numbers "
                           f"(x, y, z in m, robot frame), got {value!r}")
    return np.asarray(value, dtype=float)


def _limits(path: Path, table: Any, prefix: str, default: tuple[float, float]
            ) -> tuple[float, float]:
    if not isinstance(table, dict):
        return default
    out = []
    for end, value in zip(("min", "max"), default, strict=True):
        key = f"{prefix}_{end}_m"
        raw = table.get(key, value)
        if isinstance(raw, bool) or not isinstance(raw, int | float) or not math.isfinite(raw):
            raise RigFileError(f"rig file {path}: [limits] {key} must be a finite number (m)")
        out.append(float(raw))
    if out[0] >= out[1]:
        raise RigFileError(f"rig file {path}: [limits] {prefix}_min_m must be below "
                           f"{prefix}_max_m")
    return out[0], out[1]


def rig_from_dict(data: dict[str, Any], robot: Robot, path: Path) -> Rig:
    """A :class:`Rig` from a parsed rig TOML (see module docstring); ``path`` for messages."""
    corners = data.get("corners")
    if not isinstance(corners, dict) or not corners:
        raise RigFileError(f"rig file {path}: missing [corners] table (corner_k = [x, y, z] "
                           "in m, robot frame, one per leg)")
    ids: list[int] = []
    points: list[np.ndarray] = []
    for key, value in corners.items():
        m = _KEY.match(key)
        if m is None:
            raise RigFileError(f"rig file {path}: [corners] key {key!r} is not corner_k "
                               f"(k = 1..{robot.n_legs})")
        k = int(m.group(1))
        if not 1 <= k <= robot.n_legs and len(corners) > robot.n_legs:
            raise RigFileError(
                f"rig file {path}: [corners] names {len(corners)} corners but {robot.name} "
                f"has {robot.n_legs} legs; a rig gives one corner per leg (corner_1 .. "
                f"corner_{robot.n_legs})")
        if not 1 <= k <= robot.n_legs:
            raise RigFileError(f"rig file {path}: [corners] {key}: corner numbers run "
                               f"1..{robot.n_legs} (one per leg)")
        ids.append(k)
        points.append(_point(path, key, value))
    if len(ids) != robot.n_legs:
        missing = sorted(set(range(1, robot.n_legs + 1)) - set(ids))
        raise RigFileError(
            f"rig file {path}: [corners] names {len(ids)} corners but {robot.name} has "
            f"{robot.n_legs} legs (missing {', '.join(f'corner_{k}' for k in missing)}); "
            "give every corner's laser spot")
    order = np.argsort(ids)
    tires_table = data.get("tires", {})
    tire_ids: tuple[int, ...] = tuple(range(1, robot.n_legs + 1))
    if isinstance(tires_table, dict) and "tires" in tires_table:
        raw = tires_table["tires"]
        if not (isinstance(raw, list) and all(isinstance(v, int) and not isinstance(v, bool)
                                              and 1 <= v <= robot.n_legs for v in raw)):
            raise RigFileError(f"rig file {path}: [tires] tires must list tire numbers "
                               f"1..{robot.n_legs}")
        tire_ids = tuple(sorted(set(raw)))
    limits = data.get("limits")
    return Rig(corner_ids=tuple(int(ids[i]) for i in order),
               corners_base_m=np.stack([points[i] for i in order]),
               tire_ids=tire_ids,
               corner_range_m=_limits(path, limits, "corner", CORNER_RANGE_M),
               tire_range_m=_limits(path, limits, "tire", TIRE_RANGE_M),
               source=str(path))


def load_rig(path: str | Path, robot: Robot) -> Rig:
    """Read a rig TOML file; raises :class:`RigFileError` naming the file and key."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError as err:
        raise RigFileError(f"rig file {p} does not exist; give the path of a TOML file with a "
                           "[corners] table") from err
    except OSError as err:
        raise RigFileError(f"cannot read rig file {p}: {err.strerror}") from err
    except UnicodeDecodeError as err:
        raise RigFileError(f"rig file {p} is not UTF-8 text") from err
    except tomllib.TOMLDecodeError as err:
        raise RigFileError(f"rig file {p} is not valid TOML: {err}") from err
    return rig_from_dict(data, robot, p)
