"""The springs file (TOML, docs/formats.md): written by ``swaylab calibrate``, read by all.

In: a path (read) or a :class:`~pipeline.statics.springs.Springs` with optional 1-sigma values
and a fit summary (write). Out: a :class:`SpringsFile` (read) or the file's text (write).

Format (N/m, N; unknown keys ignored, missing required ones an error)::

    model = "linear"            # or "two_stage" (then k_zz2 and f_break_n per leg)
    [leg1]                      # one table per leg, leg1 .. legL
    k_xx = 27450.0              # missing = k_zz (isotropic)
    k_yy = 27450.0              # missing = k_zz
    k_zz = 39200.0              # required
    k_zz_sigma = 310.0          # optional 1-sigma (likewise k_xx_sigma, k_yy_sigma, ...)
    [fit]                       # optional: mode, holds, correlation, residuals, ...
    [fit.robot]                 # the robot the springs are for (written by every writer)
    name = "ATHLETE"
    n_legs = 6
    urdf_sha256 = "..."
    [imu]                       # optional: the IMU's mounting in {R} (calibration's imu mode)
    mounting_rotvec_rad = [0.0349, 0.0, 0.0]   # rotation vector m: R_imu = R_body exp([m]x)
    mounting_sigma_rad = [1e-4, 1e-4, 1e-4]    # optional 1-sigma per component

Reading for a robot (:func:`read_springs_file` with ``robot``): a file whose leg count (its
``[fit.robot] n_legs``, else its ``[legN]`` tables) is not the robot's is refused
(:class:`~pipeline.fileio.errors.SpringsLegCountError`); a file recorded for another robot
with the same leg count is read with a warning (:attr:`SpringsFile.warnings`).

The ``[imu]`` table is read by ``swaylab estimate --springs`` and ``swaylab run``: the
estimator takes the IMU's attitude and rates into {R} with it. In imu mode the mounting also
absorbs the calibration site's absolute tilt (docs/formats.md: unknown keys are ignored, so older
readers skip the table).

A JSON springs file (the simulator's form, ``{"model": ..., "k_xx": [L], "k_yy": [L],
"k_zz": [L], "k_zz2": [L], "f_break_n": [L]}``, scalars broadcast to every leg, or a whole
``NAME.truth.json``, whose ``springs`` block it is) is accepted as an alias by
:func:`read_springs_file`; :func:`springs_to_json` and :func:`springs_from_json` write and read
that form (the truth sidecar's and ``estimate.json``'s springs). The model is spelled
``two_stage``; ``two-stage`` (older files) is read as its alias.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import tomli_w

from pipeline.errors import SpringsError
from pipeline.fileio.errors import InputFileError, SpringsFileError, SpringsLegCountError
from pipeline.fileio.inputs import check_input_path
from pipeline.fileio.markers import marker_line
from pipeline.statics.springs import Springs

if TYPE_CHECKING:
    from pipeline.robot.model import Robot

SPRINGS = "springs"
"""The output marker of a springs file: its first line, ``# swaylab-output: springs ...``
(a TOML comment, which every reader skips; :mod:`pipeline.fileio.markers`)."""

MODELS = ("linear", "two_stage")
MODEL_ALIASES = {"two-stage": "two_stage"}
"""Older spellings read as the model they name (never written)."""
KEYS = ("k_xx", "k_yy", "k_zz", "k_zz2", "f_break_n")


@dataclass(frozen=True)
class SpringsFile:
    """A springs file read back.

    springs: the validated per-foot stiffness. sigma: key (``k_zz``, ...) -> (L,) 1-sigma N/m
    (only the keys the file gives for every leg). fit: the ``[fit]`` table as read (may be
    empty). source: the file path as given. imu_mounting_rotvec_rad: (3,) the ``[imu]``
    table's ``mounting_rotvec_rad``, rad (None without one). warnings: what the reader should
    be told (a file recorded for another robot of the same leg count).
    """

    springs: Springs
    sigma: dict[str, np.ndarray] = field(default_factory=dict)
    fit: dict[str, Any] = field(default_factory=dict)
    source: str = ""
    imu_mounting_rotvec_rad: np.ndarray | None = None
    warnings: tuple[str, ...] = ()

    @property
    def robot(self) -> dict[str, Any] | None:
        """The ``[fit.robot]`` record (name, n_legs, urdf_sha256, ...), or None."""
        rec = self.fit.get("robot")
        return dict(rec) if isinstance(rec, dict) else None


def robot_record(robot: Robot) -> dict[str, Any]:
    """The ``[fit.robot]`` table of a springs file for ``robot``: name, robot_file, urdf,
    urdf_sha256, n_legs, joints_per_leg (:func:`pipeline.robot.identity.robot_identity`)."""
    from pipeline.robot.identity import robot_identity

    ident = robot_identity(robot)
    return {k: ident[k] for k in ("name", "robot_file", "urdf", "urdf_sha256", "n_legs",
                                  "joints_per_leg") if ident.get(k) is not None}


def file_leg_count(doc: dict[str, Any]) -> int | None:
    """How many legs a parsed springs TOML or JSON document is for: its ``[fit.robot] n_legs``,
    else the largest N of its ``[legN]`` tables (TOML; a table missing below it is named by
    the reader) or the number of ``k_zz`` values (JSON)."""
    fit = doc.get("fit")
    rec = fit.get("robot") if isinstance(fit, dict) else None
    n = rec.get("n_legs") if isinstance(rec, dict) else None
    if isinstance(n, int) and not isinstance(n, bool) and n > 0:
        return n
    if isinstance(doc.get("springs"), dict):
        doc = doc["springs"]
    k_zz = doc.get("k_zz")
    if isinstance(k_zz, list):
        return len(k_zz)
    numbers = [int(key[3:]) for key, value in doc.items()
               if isinstance(value, dict) and key.startswith("leg") and key[3:].isdigit()]
    return max(numbers, default=0) or None


def _check_robot(doc: dict[str, Any], source: str, robot: Robot) -> tuple[str, ...]:
    """Refuse a springs document for another number of legs than ``robot``'s; the warning
    for one recorded for another robot of the same leg count."""
    n = file_leg_count(doc)
    if n is not None and n != robot.n_legs:
        fit = doc.get("fit")
        rec = fit.get("robot") if isinstance(fit, dict) else None
        made = f" (made for {rec.get('name')})" if isinstance(rec, dict) and rec.get("name") \
            else ""
        raise SpringsLegCountError(
            f"springs file {source} is for {n} legs{made}, robot {robot.name} has "
            f"{robot.n_legs}; give a springs file of this robot (swaylab calibrate --robot "
            "FILE writes one), or the --robot the file was made for")
    fit = doc.get("fit")
    rec = fit.get("robot") if isinstance(fit, dict) else None
    if not isinstance(rec, dict):
        return ()
    mine = robot_record(robot)
    sha = rec.get("urdf_sha256")
    if rec.get("name") != mine["name"] or (sha and mine.get("urdf_sha256")
                                           and sha != mine["urdf_sha256"]):
        return (f"springs file {source} was made for robot {rec.get('name')!r} "
                f"({'another URDF' if rec.get('name') == mine['name'] else 'another robot'}), "
                f"used for {robot.name}: same leg count, check that its feet are this robot's",)
    return ()


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SpringsFileError(f"{where} must be a number (N/m), got {value!r}")
    x = float(value)
    if not math.isfinite(x) or x <= 0:
        raise SpringsFileError(f"{where} is {x!r}; stiffness must be finite and > 0")
    return x


def _model(raw: Any, source: str) -> str:
    model = "linear" if raw is None else MODEL_ALIASES.get(str(raw), str(raw))
    if model not in MODELS:
        raise SpringsFileError(f"{source}: model = {raw!r}; use one of {', '.join(MODELS)}")
    return model


def springs_from_toml(doc: dict[str, Any], n_legs: int, source: str) -> SpringsFile:
    """Validate a parsed springs TOML document (see module docstring)."""
    model = _model(doc.get("model"), source)
    per: dict[str, list[float]] = {k: [] for k in KEYS}
    sig: dict[str, list[float]] = {}
    for leg in range(1, n_legs + 1):
        table = doc.get(f"leg{leg}")
        if not isinstance(table, dict):
            raise SpringsFileError(f"{source}: table [leg{leg}] is missing; the robot has "
                                   f"{n_legs} legs, give [leg1] .. [leg{n_legs}]")
        if "k_zz" not in table:
            raise SpringsFileError(f"{source}: [leg{leg}] has no k_zz (N/m)")
        k_zz = _number(table["k_zz"], f"{source}: [leg{leg}] k_zz")
        per["k_zz"].append(k_zz)
        for key in ("k_xx", "k_yy"):
            per[key].append(_number(table[key], f"{source}: [leg{leg}] {key}")
                            if key in table else k_zz)
        if model == "two_stage":
            for key in ("k_zz2", "f_break_n"):
                if key not in table:
                    raise SpringsFileError(f"{source}: model two_stage needs {key} in "
                                           f"[leg{leg}]")
                per[key].append(_number(table[key], f"{source}: [leg{leg}] {key}"))
        for key, value in table.items():
            if key.endswith("_sigma") and key[:-6] in KEYS:
                if isinstance(value, bool) or not isinstance(value, int | float) \
                        or not math.isfinite(float(value)) or value < 0:
                    raise SpringsFileError(f"{source}: [leg{leg}] {key} must be a number >= 0, "
                                           f"got {value!r}")
                sig.setdefault(key[:-6], []).append(float(value))
    try:
        springs = Springs.create(
            n_legs, np.array(per["k_xx"]), np.array(per["k_yy"]), np.array(per["k_zz"]),
            k_zz2=np.array(per["k_zz2"]) if model == "two_stage" else None,
            f_break_n=np.array(per["f_break_n"]) if model == "two_stage" else None)
    except SpringsError as err:
        raise SpringsFileError(f"{source}: {err}") from err
    sigma = {k: np.array(v) for k, v in sig.items() if len(v) == n_legs}
    fit = doc.get("fit") if isinstance(doc.get("fit"), dict) else {}
    return SpringsFile(springs=springs, sigma=sigma, fit=dict(fit or {}), source=source,
                       imu_mounting_rotvec_rad=_imu_mounting(doc.get("imu"), source))


def _imu_mounting(table: Any, source: str) -> np.ndarray | None:
    """The ``[imu]`` table's mounting rotation vector (3,) rad, or None without one."""
    if not isinstance(table, dict) or "mounting_rotvec_rad" not in table:
        return None
    value = table["mounting_rotvec_rad"]
    ok = (isinstance(value, list) and len(value) == 3
          and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value))
    if not ok or not all(math.isfinite(float(v)) for v in value):
        raise SpringsFileError(f"{source}: [imu] mounting_rotvec_rad must be three finite "
                               f"numbers (a rotation vector, rad), got {value!r}")
    return np.array(value, dtype=float)


def springs_from_json(doc: Any, n_legs: int | None = None, source: str = "springs") -> Springs:
    """Springs from the JSON form (module docstring; a dict with a ``springs`` block is read
    through it). ``n_legs`` None: as many as ``k_zz`` lists. Raises SpringsFileError naming
    ``source``."""
    if isinstance(doc, dict) and isinstance(doc.get("springs"), dict):
        doc = doc["springs"]  # a whole NAME.truth.json
    if not isinstance(doc, dict) or "k_zz" not in doc:
        raise SpringsFileError(f"{source}: a JSON springs file needs k_zz (per leg, N/m)")
    model = _model(doc.get("model", "two_stage" if "k_zz2" in doc else None), source)
    if model == "two_stage" and ("k_zz2" not in doc or "f_break_n" not in doc):
        raise SpringsFileError(f"{source}: model two_stage needs k_zz2 and f_break_n")
    try:
        k_zz = doc["k_zz"]
        n = n_legs if n_legs is not None else len(k_zz)
        return Springs.create(
            n, doc.get("k_xx") or k_zz, doc.get("k_yy") or k_zz, k_zz,
            k_zz2=doc.get("k_zz2") if model == "two_stage" else None,
            f_break_n=doc.get("f_break_n") if model == "two_stage" else None)
    except SpringsError as err:
        raise SpringsFileError(f"{source}: {err}") from err
    except (TypeError, ValueError) as err:
        raise SpringsFileError(f"{source}: spring constants must be numbers ({err})") from err


def springs_to_json(springs: Springs) -> dict[str, Any]:
    """The JSON form (N/m; ``f_break_n`` N) of ``springs``; :func:`springs_from_json` reads it
    back."""
    out: dict[str, Any] = {"model": springs.model,
                           "k_xx": springs.k_xx_n_per_m.tolist(),
                           "k_yy": springs.k_yy_n_per_m.tolist(),
                           "k_zz": springs.k_zz_n_per_m.tolist()}
    if springs.k_zz2_n_per_m is not None and springs.f_break_n is not None:
        out["k_zz2"] = springs.k_zz2_n_per_m.tolist()
        out["f_break_n"] = springs.f_break_n.tolist()
    return out


def read_springs_file(path: str | Path, n_legs: int, *, robot: Robot | None = None
                      ) -> SpringsFile:
    """Read a springs file (TOML; JSON accepted as an alias) for a robot of ``n_legs`` legs.

    With ``robot`` (whose leg count is ``n_legs``): a file for another leg count raises
    :class:`~pipeline.fileio.errors.SpringsLegCountError` naming the file, both counts and
    what to do; one recorded (``[fit.robot]``) for another robot of the same leg count is
    read, with a warning in :attr:`SpringsFile.warnings`.
    """
    p = Path(path)
    try:
        check_input_path(p, "springs file")
    except InputFileError as err:
        raise SpringsFileError(str(err)) from err
    try:
        raw = p.read_bytes()
    except IsADirectoryError as err:
        raise SpringsFileError(f"springs file {p} is a directory; give a .toml file") from err
    except OSError as err:
        raise SpringsFileError(f"cannot read springs file {p}: {err.strerror}") from err
    text = raw.decode("utf-8", errors="replace")
    if p.suffix.lower() == ".json" or text.lstrip().startswith("{"):
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as err:
            raise SpringsFileError(f"springs file {p} is not valid JSON: {err}") from err
        notes = _check_robot(doc, str(p), robot) if robot is not None and isinstance(
            doc, dict) else ()
        return SpringsFile(springs=springs_from_json(doc, n_legs, str(p)), source=str(p),
                           warnings=notes)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SpringsFileError(f"springs file {p} is not valid TOML: {err}") from err
    notes = _check_robot(doc, str(p), robot) if robot is not None else ()
    sf = springs_from_toml(doc, n_legs, str(p))
    return SpringsFile(springs=sf.springs, sigma=sf.sigma, fit=sf.fit, source=sf.source,
                       imu_mounting_rotvec_rad=sf.imu_mounting_rotvec_rad, warnings=notes)


def _toml_safe(value: Any) -> Any:
    """Convert numpy values and None for tomli_w (None values are dropped)."""
    if isinstance(value, dict):
        return {str(k): _toml_safe(v) for k, v in value.items() if v is not None}
    if isinstance(value, list | tuple):
        return [_toml_safe(v) for v in value if v is not None]
    if isinstance(value, np.ndarray):
        return _toml_safe(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def springs_file_text(springs: Springs, *, sigma: dict[str, np.ndarray] | None = None,
                      fit: dict[str, Any] | None = None, comment: str = "",
                      imu_mounting_rotvec_rad: np.ndarray | None = None,
                      imu_mounting_sigma_rad: np.ndarray | None = None,
                      robot: Robot | None = None) -> str:
    """The springs file for ``springs`` (see module docstring) as TOML text.

    ``sigma``: key -> (L,) 1-sigma in N/m (written as ``KEY_sigma`` per leg). ``fit``: any
    JSON-like dict, written as the ``[fit]`` table (None values dropped). ``comment``: lines
    written as TOML comments at the top, after the output marker (the first line).
    ``imu_mounting_rotvec_rad`` (3,) and its sigma: written as the ``[imu]`` table (module
    docstring). ``robot``: recorded as the ``[fit.robot]`` table (:func:`robot_record`; its
    leg count must be the springs').
    """
    if robot is not None and robot.n_legs != springs.n_legs:
        raise SpringsError(f"springs of {springs.n_legs} legs cannot be written for robot "
                           f"{robot.name} of {robot.n_legs} legs")
    doc: dict[str, Any] = {"model": springs.model}
    for i in range(springs.n_legs):
        table: dict[str, Any] = {
            "k_xx": float(springs.k_xx_n_per_m[i]),
            "k_yy": float(springs.k_yy_n_per_m[i]),
            "k_zz": float(springs.k_zz_n_per_m[i]),
        }
        if springs.k_zz2_n_per_m is not None and springs.f_break_n is not None:
            table["k_zz2"] = float(springs.k_zz2_n_per_m[i])
            table["f_break_n"] = float(springs.f_break_n[i])
        for key, values in (sigma or {}).items():
            table[f"{key}_sigma"] = float(np.asarray(values, dtype=float)[i])
        doc[f"leg{i + 1}"] = table
    fit = dict(fit or {})
    if robot is not None:
        fit["robot"] = robot_record(robot)
    if fit:
        doc["fit"] = _toml_safe(fit)
    if imu_mounting_rotvec_rad is not None:
        imu: dict[str, Any] = {"mounting_rotvec_rad": [
            float(v) for v in np.asarray(imu_mounting_rotvec_rad, dtype=float)]}
        if imu_mounting_sigma_rad is not None:
            imu["mounting_sigma_rad"] = [float(v) for v in
                                         np.asarray(imu_mounting_sigma_rad, dtype=float)]
        doc["imu"] = imu
    head = marker_line(SPRINGS) + "".join(f"# {line}\n" for line in comment.splitlines())
    return head + tomli_w.dumps(doc)
