"""The ``results.json`` document: its schema, validation, reading and writing.

In: a results document (a JSON-ready dict built by :mod:`pipeline.job.results`, or a file). Out: the
same document validated (:func:`validate`), loaded (:func:`load_results`) or written
(:func:`results_json_text`, the exact bytes every writer uses, so the same results give the
same file). The report (:mod:`reports.html`, :mod:`reports.pdf`) reads nothing else.

Conventions: SI units; torque ratios are fractions (0.83 = 83 % of tau_max); times of a walk
in s from its first joint-state sample (header stamp ``t0_s``); non-finite numbers are
``null``. Top-level keys (the README's
"results.json" section documents every field):

* ``schema`` (``"swaylab-results"``), ``schema_version`` (int), ``swaylab_version``;
* ``complete`` (bool: every stage ran), ``failures`` (list of ``{stage, item, error}``);
* ``run``: ``robot`` {name, n_legs, n_joints, mass_kg}, ``payload_kg``, ``logs`` (per log
  ``role``, ``name``, ``format``, ``duration_s``, ``n_samples``, ``rates_hz``, ``warnings``),
  ``springs_input`` {kind: calibration|file|default, name}, ``rig``, ``stages`` (per stage
  ``stage``, ``item``, ``status`` ok|failed|skipped, ``wall_s``, ``summary``),
  ``thresholds`` {fail_ratio, warn_ratio};
* ``springs``: ``model``, ``mode``, ``source``, per leg ``k_zz``, ``k_zz_sigma`` (or null),
  ``k_xx``, ``k_yy`` (N/m);
* ``calibration``: null or the fit (mode, model, converged, identifiable, rank,
  condition_number, parameter_names, sigma, correlation, unidentified, n_holds, residuals,
  loho_error, warnings);
* ``reference`` and ``sway``: null or one walk each (:data:`WALK_KEYS`), whose ``steps`` are
  ``{step, leg, t_start, t_end, measured_peak, estimated_peak, predicted_reference_peak,
  predicted_sway_peak, critical_joint, ...}``; ``summary`` (one sentence: how many walks the
  log holds and what lay between them), ``segments`` (:data:`SEGMENT_KEYS`: the continuous
  walks of the log, each estimated and predicted on its own) and ``footfalls``
  (:data:`FOOTFALL_KEYS`: every stance of every foot with its ground height) when present.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pipeline.fileio.jsonsafe import json_safe
from reports.errors import ResultsFileError

SCHEMA = "swaylab-results"
SCHEMA_VERSION = 1
WALK_ROLES = ("reference", "sway")
"""The walks a run reports, in order: the reference-gait log and the sway-gait log."""

TOP_KEYS = ("schema", "schema_version", "swaylab_version", "complete", "failures", "run",
            "springs", "calibration", *WALK_ROLES)
RUN_KEYS = ("robot", "payload_kg", "logs", "springs_input", "stages", "thresholds")
SPRINGS_KEYS = ("model", "mode", "source", "k_zz", "k_zz_sigma", "k_xx", "k_yy")
WALK_KEYS = ("log", "status", "error", "steps", "moves", "predicted_moves", "approaches",
             "peaks", "sensors", "series", "estimate", "prediction")
STEP_KEYS = ("step", "leg", "t_start", "t_end", "measured_peak", "estimated_peak",
             "predicted_reference_peak", "predicted_sway_peak", "critical_joint")
MOVE_KEYS = ("index", "kind", "leg", "step", "t_start", "t_end", "measured_peak",
             "estimated_peak", "critical_joint")
FOOTFALL_KEYS = ("leg", "step", "t_down", "t_up", "ground_z_m", "ground_z_sigma_m", "x_m",
                 "y_m")
SEGMENT_KEYS = ("index", "t_start", "t_end", "reason", "first_step", "n_steps", "prediction")
APPROACH_KEYS = ("name", "peak", "peak_step", "critical_joint", "friction_needed",
                 "n_infeasible", "payload_capacity_kg", "tolerances")


def _need(obj: Any, keys: tuple[str, ...], where: str) -> None:
    if not isinstance(obj, Mapping):
        raise ResultsFileError(f"{where} must be an object, got {type(obj).__name__}")
    missing = [k for k in keys if k not in obj]
    if missing:
        raise ResultsFileError(f"{where} lacks {', '.join(missing)}")


def _list(obj: Any, where: str) -> list[Any]:
    if not isinstance(obj, list):
        raise ResultsFileError(f"{where} must be a list, got {type(obj).__name__}")
    return obj


def _ratio(value: Any, where: str) -> None:
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ResultsFileError(f"{where} must be a number (a fraction of tau_max) or null")
    if value < 0:
        raise ResultsFileError(f"{where} is {value}; torque ratios are >= 0")


def _walk(walk: Any, role: str) -> None:
    where = f"results {role}"
    _need(walk, WALK_KEYS, where)
    for i, step in enumerate(_list(walk["steps"], f"{where}.steps")):
        _need(step, STEP_KEYS, f"{where}.steps[{i}]")
        for key in ("measured_peak", "estimated_peak", "predicted_reference_peak",
                    "predicted_sway_peak"):
            _ratio(step[key], f"{where}.steps[{i}].{key}")
    for i, move in enumerate(_list(walk["moves"], f"{where}.moves")):
        _need(move, MOVE_KEYS, f"{where}.moves[{i}]")
    for key, keys in (("footfalls", FOOTFALL_KEYS), ("segments", SEGMENT_KEYS)):
        for i, row in enumerate(_list(walk.get(key, []), f"{where}.{key}")):
            _need(row, keys, f"{where}.{key}[{i}]")
    for i, app in enumerate(_list(walk["approaches"], f"{where}.approaches")):
        _need(app, APPROACH_KEYS, f"{where}.approaches[{i}]")
        _ratio(app["peak"], f"{where}.approaches[{i}].peak")


def validate(doc: Any) -> dict[str, Any]:
    """Check ``doc`` against the schema (module docstring); return it. Raises
    :class:`~reports.errors.ResultsFileError` naming the first offending field."""
    _need(doc, TOP_KEYS, "results")
    if doc["schema"] != SCHEMA:
        raise ResultsFileError(f"results.schema is {doc['schema']!r}, expected {SCHEMA!r}")
    if doc["schema_version"] != SCHEMA_VERSION:
        raise ResultsFileError(f"results.schema_version is {doc['schema_version']!r}; this "
                               f"swaylab reads version {SCHEMA_VERSION}: rerun swaylab run")
    _need(doc["run"], RUN_KEYS, "results.run")
    _list(doc["failures"], "results.failures")
    if not isinstance(doc["complete"], bool):
        raise ResultsFileError("results.complete must be true or false")
    if doc["springs"] is not None:
        _need(doc["springs"], SPRINGS_KEYS, "results.springs")
        _list(doc["springs"]["k_zz"], "results.springs.k_zz")
    for role in WALK_ROLES:
        if doc[role] is not None:
            _walk(doc[role], role)
    return dict(doc)


def results_json_text(doc: Mapping[str, Any]) -> str:
    """The exact text of ``results.json`` (sorted keys kept in build order, 1-space indent)."""
    return json.dumps(json_safe(doc), indent=1, allow_nan=False, ensure_ascii=False) + "\n"


def load_results(path: str | Path) -> dict[str, Any]:
    """Read and validate a ``results.json`` (a file, or a directory holding one)."""
    p = Path(path)
    if p.is_dir():
        p = p / "results.json"
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError as err:
        raise ResultsFileError(f"{p}: no such file; run `swaylab run -o DIR` first") from err
    except OSError as err:
        raise ResultsFileError(f"{p}: cannot read ({err.strerror})") from err
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as err:
        raise ResultsFileError(f"{p}: not JSON ({err.msg} at line {err.lineno})") from err
    try:
        return validate(doc)
    except ResultsFileError as err:
        raise ResultsFileError(f"{p}: {err}") from err
