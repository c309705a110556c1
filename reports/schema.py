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
* ``robot``: the robot every stage used (:func:`pipeline.robot.identity.robot_identity`:
  ``name``, ``robot_file``, ``urdf``, ``urdf_sha256``, ``n_legs``, ``joints_per_leg``,
  ``leg_names``, ``mass_kg``, ``default``); version 2 files have none (they were made for
  the shipped ATHLETE): :func:`validate` reads them with ``robot`` null;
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
  predicted_sway_peak, critical_joint, ...}``, optionally with ``body_schedule`` (one of
  :data:`BODY_SCHEDULES` or null: how the prediction placed the body during the step) and
  ``body_schedule_reason`` (a string or null); ``summary`` (one sentence: how many walks the
  log holds and what lay between them), ``segments`` (:data:`SEGMENT_KEYS`: the continuous
  walks of the log, each estimated and predicted on its own) and ``footfalls``
  (:data:`FOOTFALL_KEYS`: every stance of every foot with its ground height) when present.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NoReturn

from pipeline.fileio.jsonsafe import json_safe
from reports.errors import ResultsFileError

SCHEMA = "swaylab-results"
SCHEMA_VERSION = 3
"""2: the run's and each walk's ``verdict`` (required); 3: the top-level ``robot``."""
READABLE_VERSIONS = (2, 3)
"""Versions :func:`validate` reads (a version 2 file: ``robot`` null, the shipped ATHLETE)."""
VERDICT_LEVELS = ("PASS", "WARN", "NO DATA", "FAIL")
"""The verdict levels, best first (:mod:`pipeline.job.verdict` says the rule)."""
WALK_ROLES = ("reference", "sway")
"""The walks a run reports, in order: the reference-gait log and the sway-gait log."""

BODY_SCHEDULES = ("rule", "logged", "unreachable")
"""Per step, the body schedule of the prediction: the thesis' reference rule, the commanded
pose the log shows (where the rule cannot reach), or none (the step is not predicted)."""

# ---- a compact typed validator: each spec checks a value at a key path ----------------------

def _got(value: Any) -> str:
    """What a wrong value is, for the message (short: log strings may be long)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f"the text {value[:40]!r}"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, Mapping):
        return "an object"
    if isinstance(value, int | float):
        return repr(value)
    return type(value).__name__


def _fail(path: str, expected: str, value: Any) -> NoReturn:
    raise ResultsFileError(f"{path or 'the document'} must be {expected}, got {_got(value)}")


class Spec:
    """What one value of the document must be; :meth:`check` raises naming its key path."""

    expected = "a value"
    null = False

    def check(self, value: Any, path: str) -> None:
        if value is None:
            if not self.null:
                _fail(path, self.expected, value)
            return
        self.check_value(value, path)

    def check_value(self, value: Any, path: str) -> None:
        """Check a value that is not null."""


class Opt(Spec):
    """``spec`` or null."""

    def __init__(self, spec: Spec) -> None:
        self.spec, self.null, self.expected = spec, True, f"{spec.expected} or null"

    def check_value(self, value: Any, path: str) -> None:
        self.spec.check(value, path)


class AnyValue(Spec):
    """Anything JSON (shown as text by the report)."""

    null = True


class Str(Spec):
    expected = "a text"

    def check_value(self, value: Any, path: str) -> None:
        if not isinstance(value, str):
            _fail(path, self.expected, value)


class Bool(Spec):
    expected = "true or false"

    def check_value(self, value: Any, path: str) -> None:
        if not isinstance(value, bool):
            _fail(path, self.expected, value)


class Num(Spec):
    """A finite number (JSON has no inf/NaN: swaylab writes null), optionally >= ``low``;
    ``integer``: a whole number."""

    def __init__(self, low: float | None = None, *, integer: bool = False,
                 above: bool = False) -> None:
        self.low, self.integer, self.above = low, integer, above
        what = "an integer" if integer else "a number"
        bound = "" if low is None else f" {'>' if above else '>='} {low:g}"
        self.expected = what + bound

    def check_value(self, value: Any, path: str) -> None:
        kind = int if self.integer else int | float
        if isinstance(value, bool) or not isinstance(value, kind) \
                or not math.isfinite(value):
            _fail(path, self.expected, value)
        if self.low is not None and (value <= self.low if self.above else value < self.low):
            _fail(path, self.expected, value)


class Either(Spec):
    """One of ``specs`` (none null)."""

    def __init__(self, *specs: Spec) -> None:
        self.specs = specs
        self.expected = " or ".join(s.expected for s in specs)

    def check_value(self, value: Any, path: str) -> None:
        for spec in self.specs:
            try:
                spec.check(value, path)
            except ResultsFileError:
                continue
            return
        _fail(path, self.expected, value)


class Choice(Spec):
    """One of the texts ``options``."""

    def __init__(self, options: tuple[str, ...]) -> None:
        self.options = options
        self.expected = "one of " + ", ".join(options)

    def check_value(self, value: Any, path: str) -> None:
        if value not in self.options:
            _fail(path, self.expected, value)


class ListOf(Spec):
    """A list whose every item is ``item``; at least ``min_len`` items."""

    def __init__(self, item: Spec, min_len: int = 0) -> None:
        self.item, self.min_len = item, min_len
        self.expected = "a list" + (f" of at least {min_len}" if min_len else "")

    def check_value(self, value: Any, path: str) -> None:
        if not isinstance(value, list) or len(value) < self.min_len:
            _fail(path, self.expected, value)
        for i, v in enumerate(value):
            self.item.check(v, f"{path}[{i}]")


class MapOf(Spec):
    """An object whose every value is ``value`` (any keys)."""

    expected = "an object"

    def __init__(self, value: Spec) -> None:
        self.value = value

    def check_value(self, value: Any, path: str) -> None:
        if not isinstance(value, Mapping):
            _fail(path, self.expected, value)
        for k, v in value.items():
            self.value.check(v, f"{path}.{k}")


class Obj(Spec):
    """An object with the ``required`` keys (each value checked), the ``optional`` ones when
    present, and lists under the ``same_length`` keys of equal length; other keys are ignored.
    Adding a key to the document is one line in one of these dicts."""

    expected = "an object"

    def __init__(self, required: Mapping[str, Spec], optional: Mapping[str, Spec] | None = None,
                 same_length: tuple[str, ...] = ()) -> None:
        self.required, self.optional = dict(required), dict(optional or {})
        self.same_length = same_length

    def check_value(self, value: Any, path: str) -> None:
        if not isinstance(value, Mapping):
            _fail(path, self.expected, value)
        for key, spec in self.required.items():
            where = f"{path}.{key}" if path else key
            if key not in value:
                raise ResultsFileError(f"{where} is missing ({spec.expected} expected)")
            spec.check(value[key], where)
        for key, spec in self.optional.items():
            if key in value:
                spec.check(value[key], f"{path}.{key}" if path else key)
        lists = [(k, value[k]) for k in self.same_length if isinstance(value.get(k), list)]
        for key, items in lists[1:]:
            if len(items) != len(lists[0][1]):
                raise ResultsFileError(
                    f"{path}.{key} has {len(items)} values, {path}.{lists[0][0]} has "
                    f"{len(lists[0][1])}; they must match one to one")


# ---- the schema: every key the report, its tables and figures read --------------------------

TEXT, FLAG, NUMBER, TEXT_OR_NULL = Str(), Bool(), Opt(Num()), Opt(Str())
RATIO = Opt(Num(0.0))
"""A torque ratio: a fraction of tau_max >= 0, or null (not computed)."""
INT, COUNT = Num(integer=True), Num(0, integer=True)
LEG = Num(1, integer=True)
TEXTS = ListOf(TEXT)

ROBOT = Obj({"name": TEXT, "n_legs": Num(1, integer=True), "n_joints": Num(1, integer=True),
             "mass_kg": NUMBER})
ROBOT_IDENTITY = Obj({"name": TEXT, "robot_file": TEXT_OR_NULL, "urdf": TEXT_OR_NULL,
                      "urdf_sha256": TEXT_OR_NULL, "n_legs": Num(1, integer=True),
                      "joints_per_leg": Num(1, integer=True), "leg_names": TEXTS,
                      "mass_kg": NUMBER, "default": FLAG})
"""The document's ``robot`` (:func:`pipeline.robot.identity.robot_identity`)."""
LOG = Obj({"role": TEXT, "name": TEXT, "format": TEXT_OR_NULL, "duration_s": NUMBER,
           "n_samples": COUNT, "rates_hz": Opt(MapOf(NUMBER)), "warnings": TEXTS})
STAGE = Obj({"stage": TEXT, "item": TEXT_OR_NULL, "status": TEXT, "wall_s": NUMBER,
             "summary": TEXT_OR_NULL})
RUN = Obj({
    "robot": ROBOT, "payload_kg": Num(0.0), "logs": ListOf(LOG),
    "springs_input": Obj({"kind": TEXT, "name": TEXT_OR_NULL}), "rig": TEXT_OR_NULL,
    "stages": ListOf(STAGE),
    "thresholds": Obj({"fail_ratio": Num(0.0, above=True), "warn_ratio": Num(0.0, above=True)}),
})
STIFFNESS = Num(0.0, above=True)
SPRINGS = Obj({"model": TEXT, "mode": TEXT, "source": TEXT, "k_zz": ListOf(STIFFNESS, 1),
               "k_zz_sigma": Opt(ListOf(NUMBER)), "k_xx": ListOf(STIFFNESS),
               "k_yy": ListOf(STIFFNESS)},
              {"k_zz2": ListOf(STIFFNESS), "f_break_n": ListOf(STIFFNESS)},
              same_length=("k_zz", "k_xx", "k_yy", "k_zz_sigma", "k_zz2", "f_break_n"))
RESIDUAL = Obj({"hold": Either(INT, TEXT), "sensor": TEXT, "measured": NUMBER,
                "predicted": NUMBER, "sigma": NUMBER, "normalised": NUMBER})
CALIBRATION = Obj({
    "mode": TEXT, "model": TEXT, "converged": FLAG, "identifiable": FLAG, "rank": COUNT,
    "condition_number": NUMBER, "parameter_names": TEXTS, "unidentified": TEXTS,
    "n_holds": COUNT, "residuals": ListOf(RESIDUAL), "loho_error": AnyValue(),
    "warnings": TEXTS})
STEP = Obj({
    "step": INT, "leg": LEG, "t_start": NUMBER, "t_end": NUMBER, "measured_peak": RATIO,
    "estimated_peak": RATIO, "predicted_reference_peak": RATIO, "predicted_sway_peak": RATIO,
    "critical_joint": TEXT_OR_NULL, "critical_joint_measured": TEXT_OR_NULL,
    "critical_joint_predicted_reference": TEXT_OR_NULL,
    "critical_joint_predicted_sway": TEXT_OR_NULL},
    {"body_schedule": Opt(Choice(BODY_SCHEDULES)), "body_schedule_reason": TEXT_OR_NULL})
FOOTFALL = Obj({"leg": LEG, "step": COUNT, "t_down": NUMBER, "t_up": NUMBER,
                 "ground_z_m": NUMBER, "ground_z_sigma_m": NUMBER, "x_m": NUMBER,
                 "y_m": NUMBER},
                {"k_zz": Opt(Num(0.0)), "k_zz_sigma": Opt(Num(0.0)),
                 "ground": Choice(("normal", "soft", "hard", "unknown"))})
SLIP = Obj({"leg": LEG, "t_start": NUMBER, "t_end": NUMBER, "distance_m": Opt(Num(0.0)),
            "dx_m": NUMBER, "dy_m": NUMBER, "threshold_m": Opt(Num(0.0))})
WALK_MODES = ("brakes", "sag_compensating", "unknown")
"""The walking mode of a walk (:mod:`pipeline.estimate.sagmode`)."""
WALK_MODE = Obj({"mode": Opt(Choice(WALK_MODES)), "lifts": Opt(COUNT), "max_dz_m": NUMBER,
                 "max_tilt_rad": NUMBER}, {"max_dip_m": NUMBER})
TERRAIN = Obj({"ground": Choice(("flat", "slope")), "ground_option": TEXT,
               "slope_rad": NUMBER, "uphill_heading_rad": NUMBER, "reason": TEXT,
               "uneven_samples": COUNT, "max_residual_m": NUMBER, "plane_tol_m": NUMBER},
              {"tilted_fraction": NUMBER, "imu_tilt_rad": NUMBER, "imu_threshold_rad": NUMBER,
               "imu_tilt_spread_rad": NUMBER,
               "mounting_source": TEXT})
"""A walk's ground (:func:`pipeline.estimate.terrain.terrain_record`, rad and m)."""
SEGMENT = Obj({"index": COUNT, "t_start": NUMBER, "t_end": NUMBER, "reason": TEXT_OR_NULL,
               "first_step": INT, "n_steps": COUNT,
               "prediction": Obj({"status": TEXT, "error": TEXT_OR_NULL})},
              {"joint_jump_deg": NUMBER, "heading_jump_deg": NUMBER, "gap_s": NUMBER,
               "mode": WALK_MODE, "terrain": Opt(TERRAIN)})
MOVE = Obj({
    "index": INT, "kind": TEXT, "leg": Opt(LEG), "step": Opt(INT), "t_start": NUMBER,
    "t_end": NUMBER, "measured_peak": RATIO, "estimated_peak": RATIO,
    "critical_joint": TEXT_OR_NULL},
    {"critical_joint_measured": TEXT_OR_NULL})
PREDICTED_MOVE = Obj({"index": INT, "kind": TEXT, "leg": Opt(LEG), "step": Opt(INT),
                      "peak": RATIO, "critical_joint": TEXT_OR_NULL})
APPROACH = Obj({
    "name": TEXT, "peak": RATIO, "peak_step": Opt(INT), "critical_joint": TEXT_OR_NULL,
    "friction_needed": NUMBER, "n_infeasible": COUNT, "payload_capacity_kg": NUMBER,
    "tolerances": Opt(MapOf(NUMBER))})
SENSORS = Obj({"joint_names": TEXTS, "bias_nm": ListOf(NUMBER), "bias_sigma_nm": ListOf(NUMBER),
               "flagged": TEXTS},
              {"flag_reasons": MapOf(TEXT), "judged": FLAG, "judgement": TEXT},
              same_length=("joint_names", "bias_nm", "bias_sigma_nm"))
SERIES = Obj({"t": ListOf(Num()), "estimated_max_ratio": ListOf(RATIO),
              "measured_max_ratio": ListOf(RATIO)},
             same_length=("t", "estimated_max_ratio", "measured_max_ratio"))
SOURCES = ("measured", "estimated", "predicted_reference", "predicted_sway")
LEVEL = Choice(VERDICT_LEVELS)
VERDICT_PEAK = Obj({"peak": RATIO, "step": Opt(INT), "joint": TEXT_OR_NULL})
WALK_VERDICT = Obj({"level": LEVEL, "reason": TEXT_OR_NULL, "basis": TEXT_OR_NULL,
                    "measured": Opt(VERDICT_PEAK), "estimated": Opt(VERDICT_PEAK)})
RUN_VERDICT = Obj({"level": LEVEL, "walks": MapOf(LEVEL), "reason": TEXT_OR_NULL,
                   "basis": TEXT_OR_NULL})
WALK = Obj({
    "log": TEXT, "status": TEXT, "error": TEXT_OR_NULL, "steps": ListOf(STEP),
    "moves": ListOf(MOVE), "predicted_moves": MapOf(ListOf(PREDICTED_MOVE)),
    "approaches": ListOf(APPROACH), "peaks": Obj({s: RATIO for s in SOURCES}),
    "sensors": Opt(SENSORS), "series": Opt(SERIES),
    "estimate": Opt(Obj({"n_samples": COUNT, "valid_fraction": RATIO,
                         "springs_source": TEXT, "payload_kg": NUMBER, "warnings": TEXTS})),
    "prediction": Opt(Obj({"status": TEXT, "error": TEXT_OR_NULL},
                          {"n_steps": COUNT, "n_steps_predicted": COUNT,
                           "ground_note": TEXT_OR_NULL,
                           "not_predicted": ListOf(Obj({"step": INT, "leg": LEG,
                                                        "reason": TEXT_OR_NULL}))})),
    "verdict": WALK_VERDICT},
    {"t0_s": NUMBER, "summary": TEXT_OR_NULL, "segments": ListOf(SEGMENT),
     "footfalls": ListOf(FOOTFALL), "slips": ListOf(SLIP)})
FAILURE = Obj({"stage": TEXT, "item": TEXT_OR_NULL, "error": TEXT})
RESULTS = Obj({
    "schema": TEXT, "schema_version": INT, "swaylab_version": TEXT,
    "robot": Opt(ROBOT_IDENTITY), "verdict": RUN_VERDICT,
    "complete": FLAG,
    "failures": ListOf(FAILURE), "run": RUN, "springs": Opt(SPRINGS),
    "calibration": Opt(CALIBRATION), **{role: Opt(WALK) for role in WALK_ROLES}})
"""The whole document (module docstring): the keys every renderer reads, with their types."""

TOP_KEYS = tuple(RESULTS.required)
WALK_KEYS = tuple(WALK.required)
STEP_KEYS = tuple(STEP.required)


def validate(doc: Any) -> dict[str, Any]:
    """Check ``doc`` against the schema (:data:`RESULTS`), field by field and recursively;
    return it. Raises :class:`~reports.errors.ResultsFileError` naming the first offending
    key path (``reference.steps[3].leg must be ...``)."""
    if isinstance(doc, Mapping) and doc.get("schema") != SCHEMA:
        raise ResultsFileError(f"schema is {doc.get('schema')!r}, expected {SCHEMA!r} (not a "
                               "swaylab results document)")
    version = doc.get("schema_version") if isinstance(doc, Mapping) else None
    if isinstance(doc, Mapping) and version not in READABLE_VERSIONS:
        raise ResultsFileError(f"schema_version is {version!r}; this swaylab reads versions "
                               f"{', '.join(map(str, READABLE_VERSIONS))}: rerun swaylab run")
    if version == 2 and isinstance(doc, Mapping):  # made before robots were recorded: ATHLETE
        doc = {**doc, "robot": doc.get("robot")}
    RESULTS.check(doc, "")
    if version == SCHEMA_VERSION and doc["robot"] is None:
        raise ResultsFileError(f"robot must be an object (version {SCHEMA_VERSION} records the "
                               "robot), got null")
    robot = doc["robot"]
    n_legs = doc["run"]["robot"]["n_legs"]
    if robot is not None and robot["n_legs"] != n_legs:
        raise ResultsFileError(f"robot.n_legs is {robot['n_legs']}, run.robot.n_legs "
                               f"{n_legs}; they must agree")
    springs = doc["springs"]
    if springs is not None and len(springs["k_zz"]) != n_legs:
        raise ResultsFileError(f"springs.k_zz has {len(springs['k_zz'])} values; the robot "
                               f"(run.robot.n_legs) has {n_legs} legs")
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
