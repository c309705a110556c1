"""The robot file: everything swaylab needs about a robot beyond its URDF (docs/formats.md).

In: a TOML file (read with :mod:`tomllib`)::

    [robot]      name, urdf (relative to this file), base_link, foot_radius_m (alias
                 wheel_radius_m), imu_link (default base_link), payload_kg
    [[legs]]     name, joints (proximal to distal), foot_frame; one table per leg, in leg order
    [stand]      joint = angle (rad): the standing pose gaits start from; joints not named are 0
    [fixed]      joint = angle (rad): URDF joints on no leg (arm, head, lidar), held there
    [log_names]  "name in the log" = "URDF joint name", where they differ
    [defaults]   k_zz (N/m) when neither --springs nor a calibration is given; rig = "rig.toml"

Out: a frozen :class:`RobotFileSpec` of checked Python values (names, finite numbers, paths
resolved against the file's folder). Which names exist in the URDF is checked by
:func:`pipeline.robot.model.load_robot_file`, which builds the model from this spec. Every
problem raises :class:`~pipeline.errors.RobotModelError` naming the file and the key.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pipeline.errors import RobotModelError

_SECTIONS = frozenset({"robot", "legs", "stand", "fixed", "log_names", "defaults"})
_ROBOT_KEYS = frozenset({"name", "urdf", "base_link", "foot_radius_m", "wheel_radius_m",
                         "imu_link", "payload_kg"})
_DEFAULT_KEYS = frozenset({"k_zz", "rig"})


@dataclass(frozen=True)
class RobotFileSpec:
    """The checked contents of a robot file (module docstring); lengths m, angles rad, N/m."""

    path: Path
    name: str
    urdf: Path | None
    base_link: str
    foot_radius_m: float
    imu_link: str
    payload_kg: float
    legs: tuple[dict[str, Any], ...]
    stand_rad: dict[str, float] = field(default_factory=dict)
    fixed_rad: dict[str, float] = field(default_factory=dict)
    log_names: dict[str, str] = field(default_factory=dict)
    default_k_zz_n_m: float | None = None
    default_rig: Path | None = None


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError as err:
        raise RobotModelError(
            f"robot file {path} does not exist; pass the path of the robot's TOML file"
        ) from err
    except OSError as err:
        raise RobotModelError(f"cannot read robot file {path}: {err.strerror}") from err
    except tomllib.TOMLDecodeError as err:
        raise RobotModelError(f"robot file {path} is not valid TOML: {err}") from err


def _number(value: Any, where: str, path: Path, *, minimum: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise RobotModelError(f"{where} in robot file {path} must be a finite number, got "
                              f"{value!r}")
    if minimum is not None and value < minimum:
        raise RobotModelError(f"{where} in robot file {path} must be >= {minimum:g}, got {value}")
    return float(value)


def _table(cfg: dict[str, Any], key: str, path: Path) -> dict[str, Any]:
    table = cfg.get(key, {})
    if not isinstance(table, dict):
        raise RobotModelError(f"[{key}] in robot file {path} must be a table")
    return table


def _angles(cfg: dict[str, Any], key: str, path: Path) -> dict[str, float]:
    return {str(name): _number(value, f"[{key}] {name}", path)
            for name, value in _table(cfg, key, path).items()}


def _log_names(cfg: dict[str, Any], path: Path) -> dict[str, str]:
    table = _table(cfg, "log_names", path)
    out: dict[str, str] = {}
    for log_name, urdf_name in table.items():
        if not isinstance(urdf_name, str) or not urdf_name:
            raise RobotModelError(f"[log_names] {log_name!r} in robot file {path} must name a "
                                  f"URDF joint (a string), got {urdf_name!r}")
        out[str(log_name)] = urdf_name
    targets = list(out.values())
    twice = sorted({n for n in targets if targets.count(n) > 1})
    if twice:
        raise RobotModelError(f"[log_names] in robot file {path} maps several log names to "
                              f"{twice}; give each URDF joint one log name")
    return out


def _defaults(cfg: dict[str, Any], path: Path) -> tuple[float | None, Path | None]:
    table = _table(cfg, "defaults", path)
    unknown = sorted(set(table) - _DEFAULT_KEYS)
    if unknown:
        raise RobotModelError(f"[defaults] in robot file {path} has unknown keys {unknown}; "
                              "known: k_zz, rig")
    k_zz = table.get("k_zz")
    k = None if k_zz is None else _number(k_zz, "[defaults] k_zz", path, minimum=0.0)
    if k is not None and k <= 0:
        raise RobotModelError(f"[defaults] k_zz in robot file {path} must be > 0 N/m")
    rig = table.get("rig")
    if rig is not None and (not isinstance(rig, str) or not rig):
        raise RobotModelError(f"[defaults] rig in robot file {path} must be a file name")
    return k, (None if rig is None else path.parent / rig)


def read_robot_file(path: str | Path) -> RobotFileSpec:
    """Read and check the robot file at ``path`` (module docstring)."""
    path = Path(path)
    cfg = _read_toml(path)
    unknown = sorted(set(cfg) - _SECTIONS)
    if unknown:
        raise RobotModelError(f"robot file {path} has unknown sections {unknown}; known: "
                              + ", ".join(sorted(_SECTIONS)))
    robot = _table(cfg, "robot", path)
    extra = sorted(set(robot) - _ROBOT_KEYS)
    if extra:
        raise RobotModelError(f"[robot] in robot file {path} has unknown keys {extra}")
    if "foot_radius_m" in robot and "wheel_radius_m" in robot:
        raise RobotModelError(f"[robot] in robot file {path} gives both foot_radius_m and its "
                              "alias wheel_radius_m; keep one")
    radius = _number(robot.get("foot_radius_m", robot.get("wheel_radius_m", 0.0)),
                     "[robot] foot_radius_m", path, minimum=0.0)
    urdf = robot.get("urdf")
    if urdf is not None and (not isinstance(urdf, str) or not urdf):
        raise RobotModelError(f"[robot] urdf in robot file {path} must be a file name")
    base_link = str(robot.get("base_link", ""))
    legs = cfg.get("legs", [])
    if not isinstance(legs, list) or not all(isinstance(leg, dict) for leg in legs):
        raise RobotModelError(f"robot file {path}: legs must be [[legs]] tables")
    k_zz, rig = _defaults(cfg, path)
    return RobotFileSpec(
        path=path,
        name=str(robot.get("name", "")),
        urdf=None if urdf is None else path.parent / urdf,
        base_link=base_link,
        foot_radius_m=radius,
        imu_link=str(robot.get("imu_link", base_link)),
        payload_kg=_number(robot.get("payload_kg", 0.0), "[robot] payload_kg", path,
                           minimum=0.0),
        legs=tuple(legs),
        stand_rad=_angles(cfg, "stand", path),
        fixed_rad=_angles(cfg, "fixed", path),
        log_names=_log_names(cfg, path),
        default_k_zz_n_m=k_zz,
        default_rig=rig,
    )
