"""Build the ``results.json`` document from the stages' outputs (pure: no I/O, no physics).

In: what the stages return -- the robot (:class:`~pipeline.robot.model.Robot`), each log's
:class:`~pipeline.ingest.telemetry.Telemetry` metadata, a
:class:`~calibration.Calibration` or springs from a file, each walk's
:class:`~pipeline.estimate.Estimate` and the planner's walk prediction over its footfalls
(``WalkPrediction.to_dict()`` of :mod:`pipeline.gait.footfalls`). Out: the sections of the
document described in :mod:`reports.schema`, JSON-ready (fractions of tau_max, SI units).

Per step (an :class:`EstimatedStep` of the estimate, matched by step number to the planner's
steps over the same footfalls): ``measured_peak`` = bias-corrected torque sensors,
``estimated_peak`` = the model at the logged pose, ``predicted_reference_peak`` and
``predicted_sway_peak`` = the planner's reference and sway gaits over those footfalls,
counted as the estimate counts a step (:func:`pipeline.gait.steppeaks.step_peaks_from_moves`);
``body_schedule`` = how the planner placed the body during the step (``rule``: the thesis'
reference rule; ``logged``: the commanded pose the log shows, where the rule cannot reach;
``unreachable``: not predicted) and ``body_schedule_reason`` why. A step not predicted is an
honest result of the walk, not a failure of the run.
Times of a walk (steps, moves, series) are seconds from its first joint-state sample, whose
header stamp is the walk's ``t0_s``. Each walk carries its ``verdict`` and the document the
run's (:mod:`pipeline.job.verdict`: PASS / WARN / FAIL against :data:`WARN_RATIO` and
:data:`FAIL_RATIO`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pipeline import __version__
from pipeline.estimate.segments import describe
from pipeline.estimate.torque_sensors import NOT_JUDGED_DEFAULT_SPRINGS
from pipeline.fileio.jsonsafe import finite_or_none as _finite
from pipeline.fileio.jsonsafe import json_safe as clean
from pipeline.gait.steppeaks import interval_peaks, step_peaks_from_moves
from pipeline.job.segments import segment_rows
from pipeline.job.verdict import run_verdict, walk_verdict
from reports.schema import SCHEMA, SCHEMA_VERSION, WALK_ROLES

SERIES_POINTS = 1500
"""At most this many points per time series in results.json (peak of each bin kept)."""

FAIL_RATIO = 1.0
"""A move whose peak torque ratio exceeds this fraction of tau_max fails (saturation)."""
WARN_RATIO = 0.9
"""Peaks above this fraction are shown as a warning (thesis: steady-state peaks > 90 %)."""


def peak_series(t: NDArray[np.float64], values: Sequence[NDArray[np.float64]],
                max_points: int = SERIES_POINTS) -> dict[str, list[Any]]:
    """Bin ``t`` (N,) into at most ``max_points`` equal-count bins; per bin the first time and
    the peak of each of ``values`` (each (N,), NaN ignored; an all-NaN bin gives None)."""
    n = int(t.size)
    if n == 0:
        return {"t": [], "values": []}
    per = max(1, math.ceil(n / max_points))
    nb = math.ceil(n / per)
    pad = nb * per - n
    out_t = t[::per]
    peaks = []
    for v in values:
        a = np.concatenate([np.asarray(v, float), np.full(pad, np.nan)]).reshape(nb, per)
        finite = np.isfinite(a)
        m = np.where(finite, a, -np.inf).max(axis=1)
        peaks.append(np.where(finite.any(axis=1), m, np.nan))
    return {"t": out_t.tolist(), "values": [clean(p) for p in peaks]}


def robot_section(robot: Any) -> dict[str, Any]:
    """Name, legs, joints and mass (kg) of the robot model."""
    return {"name": str(robot.name), "n_legs": int(robot.n_legs),
            "n_joints": int(robot.n_joints), "mass_kg": _finite(robot.weight_n / 9.81)}


def log_section(role: str, path: Path, metadata: Any) -> dict[str, Any]:
    """One log's row of the run table from its :class:`IngestMetadata`."""
    return {"role": role, "name": path.name, "format": metadata.format,
            "duration_s": _finite(metadata.duration_s),
            "n_samples": int(metadata.message_counts.get(metadata.topics.get("joint_states",
                                                                              ""), 0)),
            "rates_hz": {str(k): _finite(v) for k, v in metadata.rates_hz.items()},
            "warnings": [str(w) for w in metadata.warnings]}


def springs_section(springs: Any, *, mode: str, source: str,
                    k_zz_sigma: Any = None) -> dict[str, Any]:
    """The springs used by every stage: per-leg k (N/m), their 1-sigma, model and origin."""
    sigma = None if k_zz_sigma is None else [_finite(s) for s in np.asarray(k_zz_sigma, float)]
    out: dict[str, Any] = {"model": springs.model, "mode": mode, "source": source,
                           "k_zz": clean(springs.k_zz_n_per_m), "k_zz_sigma": sigma,
                           "k_xx": clean(springs.k_xx_n_per_m),
                           "k_yy": clean(springs.k_yy_n_per_m)}
    if springs.k_zz2_n_per_m is not None:
        out["k_zz2"] = clean(springs.k_zz2_n_per_m)
        out["f_break_n"] = clean(springs.f_break_n)
    return out


def calibration_section(cal: Any, log_name: str) -> dict[str, Any]:
    """The fit of a :class:`~calibration.Calibration`: mode, identifiability, residuals."""
    sigma = cal.k_zz_sigma_n_per_m
    return clean({
        "log": log_name, "mode": cal.mode, "model": cal.model,
        "converged": bool(cal.converged), "identifiable": bool(cal.identifiable),
        "rank": int(cal.rank), "condition_number": _finite(cal.condition_number),
        "parameter_names": [str(p) for p in cal.parameter_names],
        "k_zz_sigma_n_per_m": None if sigma is None else np.asarray(sigma, float),
        "correlation": np.asarray(cal.correlation, float),
        "unidentified": [str(u) for u in cal.unidentified],
        "n_holds": len(cal.holds),
        "residuals": [{"hold": r["hold"], "sensor": str(r["sensor"]),
                       "measured": _finite(r["measured"]), "predicted": _finite(r["predicted"]),
                       "sigma": _finite(r["sigma"]), "normalised": _finite(r["normalised"])}
                      for r in cal.residuals],
        "loho_error": cal.loho_error, "warnings": [str(w) for w in cal.warnings]})


def _first(d: Mapping[str, Any], *keys: str) -> Any:
    for k in keys:
        if k in d:
            return d[k]
    return None


def _approaches(pred: Mapping[str, Any]) -> dict[str, Mapping[str, Any]]:
    apps = pred.get("approaches", {})
    if isinstance(apps, list):
        return {str(a["name"]): a for a in apps}
    return dict(apps)


def approach_rows(pred: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Per approach of a walk prediction: peak, where, friction, capacity, min tolerances."""
    rows = []
    for name, a in _approaches(pred).items():
        tol = a.get("tolerances") or {}
        peak_step = _first(a, "peak_step")
        crit = _first(a, "critical_joint", "peak_critical_joint")
        steps = a.get("steps") or []
        if (peak_step is None or crit is None) and steps:
            top = max(steps, key=lambda s: _finite(_first(s, "peak_tau_ratio", "peak")) or -1.0)
            peak_step = top["step"] if peak_step is None else peak_step
            crit = top.get("critical_joint") if crit is None else crit
        n_bad = a.get("n_infeasible")
        if n_bad is None:
            n_bad = sum(bool(x) for x in a.get("infeasible") or [])
        cap = a.get("capacity") or {}
        rows.append({
            "name": name, "peak": _finite(_first(a, "peak", "peak_tau_ratio", "peak_ratio")),
            "peak_step": peak_step, "critical_joint": crit,
            "friction_needed": _finite(_first(a, "friction_needed", "mu_needed_max")),
            "n_infeasible": int(n_bad),
            "payload_capacity_kg": _finite(cap.get("payload_kg")),
            "tolerances": {k: _finite(_first(tol, k, f"min_{k}")) for k in
                           ("bump_mm", "offset_mm", "slope_deg", "delta_fz_n", "delta_ft_n")}})
    return rows


def predicted_moves(pred: Mapping[str, Any]) -> dict[str, list[dict[str, Any]]]:
    """The planner's moves of the reference and sway approaches: index, kind, leg, step, peak
    over the move (:func:`interval_peaks`), critical joint."""
    out = {}
    for name, a in _approaches(pred).items():
        if name not in WALK_ROLES:
            continue
        moves = a.get("moves", [])
        out[name] = [{"index": int(m["index"]), "kind": m["kind"], "leg": m.get("leg"),
                      "step": m.get("step"), "peak": pk, "critical_joint": joint}
                     for m, (pk, joint) in zip(moves, interval_peaks(moves), strict=True)]
    return out


def step_schedules(pred: Mapping[str, Any] | None) -> dict[int, dict[str, Any]]:
    """Per step number, the planner's ``{schedule, reason}`` (empty without a prediction)."""
    if pred is None:
        return {}
    return {int(r["step"]): r for r in pred.get("step_schedules") or []}


def _pred_steps(pred: Mapping[str, Any] | None, name: str) -> dict[int, dict[str, Any]]:
    if pred is None:
        return {}
    a = _approaches(pred).get(name)
    return {} if a is None else step_peaks_from_moves(a.get("moves", []))


def _step_rows(est: Any, pred: Mapping[str, Any] | None,
               rel: Callable[[Any], float | None]) -> list[dict[str, Any]]:
    """One row per estimated step: its times (s from the walk's start, ``rel``), measured,
    estimated and predicted peak ratios with their critical joints, and its body schedule."""
    pref, psway = _pred_steps(pred, "reference"), _pred_steps(pred, "sway")
    scheds = step_schedules(pred)
    steps = []
    for s in est.steps:
        r, w = pref.get(int(s.step), {}), psway.get(int(s.step), {})
        sc = scheds.get(int(s.step), {})
        steps.append({
            "step": int(s.step), "leg": int(s.leg), "t_start": rel(s.t_start),
            "t_end": rel(s.t_end), "measured_peak": _finite(s.peak_tau_ratio_measured),
            "estimated_peak": _finite(s.peak_tau_ratio),
            "predicted_reference_peak": _finite(r.get("peak")),
            "predicted_sway_peak": _finite(w.get("peak")),
            "critical_joint": s.critical_joint,
            "critical_joint_measured": s.critical_joint_measured,
            "critical_joint_predicted_reference": r.get("critical_joint"),
            "critical_joint_predicted_sway": w.get("critical_joint"),
            "body_schedule": sc.get("schedule"), "body_schedule_reason": sc.get("reason")})
    return steps


def _move_rows(est: Any, rel: Callable[[Any], float | None]) -> list[dict[str, Any]]:
    """One row per estimated move (lift, swing, plant, shift) with its peak ratios."""
    return [{"index": int(m.index), "kind": m.kind,
             "leg": None if m.kind == "shift" or not m.leg else int(m.leg),
             "step": None if m.step is None else int(m.step), "t_start": rel(m.t_start),
             "t_end": rel(m.t_end), "measured_peak": _finite(m.peak_tau_ratio_measured),
             "estimated_peak": _finite(m.peak_tau_ratio), "critical_joint": m.critical_joint,
             "critical_joint_measured": m.critical_joint_measured} for m in est.moves]


def _sensors_table(est: Any) -> dict[str, Any]:
    """The torque sensors: biases and their sigmas (J,) N m, the flagged ones and why."""
    return {"joint_names": [str(j) for j in est.joint_names],
            "bias_nm": np.asarray(est.effort_bias, float),
            "bias_sigma_nm": np.asarray(est.effort_bias_sigma, float),
            "flagged": [str(f["joint"]) for f in est.flagged_sensors],
            "flag_reasons": {str(f["joint"]): str(f.get("reason", "flagged"))
                             for f in est.flagged_sensors},
            "judged": bool(est.sensors_judged),
            "judgement": ("judged" if est.sensors_judged
                          else NOT_JUDGED_DEFAULT_SPRINGS)}


def _estimate_table(est: Any, log_name: str) -> dict[str, Any]:
    """Samples, valid fraction, springs, payload and the estimate's own warnings (the log's
    source path replaced by its name, the ingest warnings left to the log's section)."""
    valid = np.asarray(est.valid, bool)
    return {"n_samples": int(valid.size),
            "valid_fraction": float(valid.mean()) if valid.size else None,
            "springs_source": str(est.springs_source),
            "payload_kg": _finite(est.payload_kg),
            "warnings": [str(w).replace(str(est.ingest.get("source", "\0")), log_name)
                         for w in est.warnings
                         if w not in set(est.ingest.get("warnings", []))]}


FLAT_PREDICTION = ("the prediction assumes flat ground: the planner places the log's "
                   "footfalls on a level plane, while the estimate found a slope of {deg} "
                   "(swaylab predict --slope-deg plans a slope walk)")
"""The note of a walk whose estimate found a slope (the planner over logged footfalls,
:func:`pipeline.gait.footfalls.predict_walk`, takes no slope)."""


def flat_prediction_note(segs: tuple[Any, ...]) -> str | None:
    """The :data:`FLAT_PREDICTION` note when a walk of ``segs`` stood on a slope (its
    steepest slope in degrees), else None."""
    slopes = [g.terrain["slope_rad"] for g in segs
              if getattr(g, "terrain", None) and g.terrain.get("ground") == "slope"
              and g.terrain.get("slope_rad") is not None]
    if not slopes:
        return None
    return FLAT_PREDICTION.format(deg=f"{math.degrees(max(slopes)):.1f} deg")


def _prediction_table(steps: list[dict[str, Any]], pred: Mapping[str, Any] | None,
                      pred_error: str | None, stance_only: bool, segs: tuple[Any, ...]
                      ) -> dict[str, Any]:
    """The prediction's status (skipped for a walk without steps), which steps it
    predicted or could not (with the reason), and its ``ground_note`` (the prediction's flat
    ground against a slope the estimate found, or null)."""
    if stance_only:
        return {"status": "skipped", "error": describe(segs)}
    return {"status": "ok" if pred is not None else "failed", "error": pred_error,
            "ground_note": flat_prediction_note(segs),
            "n_steps": len(steps),
            "n_steps_predicted": sum(1 for s in steps if s.get("body_schedule")
                                     in ("rule", "logged")),
            "not_predicted": [{"step": s["step"], "leg": s["leg"],
                               "reason": s.get("body_schedule_reason")}
                              for s in steps
                              if s.get("body_schedule") == "unreachable"]}


def walk_section(log_name: str, est: Any, pred: Mapping[str, Any] | None,
                 pred_error: str | None,
                 segment_status: Mapping[int, tuple[str, str | None]] | None = None
                 ) -> dict[str, Any]:
    """One walk: steps, moves, peaks, sensors, series and the prediction over its footfalls,
    its footfalls with their ground heights and the continuous walks (segments) its log holds.

    ``est``: the walk's Estimate; ``pred``: ``WalkPrediction.to_dict()`` (joined over the
    segments: :func:`pipeline.job.segments.joined_prediction`) or None when the prediction
    failed (``pred_error`` says why); ``segment_status``: per segment index (status, error)
    of its prediction.
    """
    t_all = np.asarray(est.t, float)
    t0 = float(t_all[0]) if t_all.size else 0.0

    def rel(x: Any) -> float | None:
        v = _finite(x)
        return None if v is None else v - t0

    steps = _step_rows(est, pred, rel)
    series = peak_series(t_all - t0, [np.asarray(est.max_tau_ratio, float),
                                                    np.asarray(est.max_tau_ratio_measured,
                                                               float)])

    def peak(key: str) -> float | None:
        vals = [s[key] for s in steps if s[key] is not None]
        return max(vals) if vals else None

    segs = tuple(getattr(est, "segments", ()) or ())
    stance_only = not est.steps and pred is None and pred_error is None
    section = clean({
        "log": log_name, "t0_s": t0,
        "summary": "; ".join([describe(segs), *(e for st, e in (segment_status or {}).values()
                                                 if st == "ok" and e)]) if segs else None,
        "segments": segment_rows(est, t0, segment_status or {}),
        "footfalls": footfall_rows(est, t0), "slips": slip_rows(est, t0),
        "status": "ok" if pred is not None or stance_only else "prediction failed",
        "error": pred_error, "steps": steps, "moves": _move_rows(est, rel),
        "predicted_moves": {} if pred is None else predicted_moves(pred),
        "approaches": [] if pred is None else approach_rows(pred),
        "peaks": {"measured": peak("measured_peak"), "estimated": peak("estimated_peak"),
                  "predicted_reference": peak("predicted_reference_peak"),
                  "predicted_sway": peak("predicted_sway_peak")},
        "sensors": _sensors_table(est),
        "series": {"t": series["t"], "estimated_max_ratio": series["values"][0],
                   "measured_max_ratio": series["values"][1]},
        "estimate": _estimate_table(est, log_name),
        "prediction": _prediction_table(steps, pred, pred_error, stance_only, segs)})
    section["verdict"] = walk_verdict(section, warn_ratio=WARN_RATIO, fail_ratio=FAIL_RATIO)
    return section


def footfall_rows(est: Any, t0_s: float) -> list[dict[str, Any]]:
    """The ``footfalls`` of a walk: leg, step, t_down, t_up (s from t0), ground_z_m and its
    sigma, where the tire stood (x_m, y_m in {W}: the step's plant point, or the first
    stance's contact point of its walk), and the stiffness learned while walking (k_zz,
    k_zz_sigma N/m, null when not learned; ground normal / soft / hard / unknown)."""
    plant = {int(s.step): np.asarray(s.plant_contact_world_m, float) for s in est.steps}
    segs = list(getattr(est, "segments", ()) or ())
    rows = []
    for f in getattr(est, "footfalls", ()):
        if f.step:
            xy = plant.get(int(f.step), np.full(3, np.nan))[:2]
        else:
            seg = next((g for g in reversed(segs) if g.t_start <= f.t_down), None)
            first = (est.initial_contacts_world_m if seg is None or
                     seg.initial_contacts_world_m is None else seg.initial_contacts_world_m)
            xy = np.asarray(first, float)[int(f.leg) - 1, :2]
        rows.append({"leg": int(f.leg), "step": int(f.step), "t_down": f.t_down - t0_s,
                     "t_up": f.t_up - t0_s, "ground_z_m": _finite(f.ground_z_m),
                     "ground_z_sigma_m": _finite(f.ground_z_sigma_m), "x_m": _finite(xy[0]),
                     "y_m": _finite(xy[1]), "k_zz": _finite(getattr(f, "k_zz", None)),
                     "k_zz_sigma": _finite(getattr(f, "k_zz_sigma", None)),
                     "ground": str(getattr(f, "ground", "unknown"))})
    return rows


def slip_rows(est: Any, t0_s: float) -> list[dict[str, Any]]:
    """The ``slips`` of a walk: leg, t_start, t_end (s from t0), distance_m, dx_m, dy_m
    ({W}) and the threshold_m it was judged on (:mod:`pipeline.estimate.slip`)."""
    return [{"leg": int(s.leg), "t_start": s.t_start - t0_s, "t_end": s.t_end - t0_s,
             "distance_m": _finite(s.distance_m), "dx_m": _finite(s.dx_m),
             "dy_m": _finite(s.dy_m), "threshold_m": _finite(s.threshold_m)}
            for s in getattr(est, "slips", ())]


def failed_walk(log_name: str, error: str) -> dict[str, Any]:
    """A walk whose ingest or estimate failed: no numbers, the error said (verdict NO DATA)."""
    walk: dict[str, Any] = {
        "log": log_name, "t0_s": None, "status": "failed", "error": error,
        "summary": None, "segments": [], "footfalls": [], "slips": [], "steps": [],
        "moves": [], "predicted_moves": {}, "approaches": [],
        "peaks": {"measured": None, "estimated": None, "predicted_reference": None,
                  "predicted_sway": None},
        "sensors": None, "series": None, "estimate": None,
        "prediction": {"status": "skipped", "error": error, "n_steps": 0,
                       "n_steps_predicted": 0, "not_predicted": []}}
    walk["verdict"] = walk_verdict(walk, warn_ratio=WARN_RATIO, fail_ratio=FAIL_RATIO)
    return walk


def assemble(*, robot: Mapping[str, Any], identity: Mapping[str, Any], payload_kg: float,
             logs: list[dict[str, Any]],
             springs_input: dict[str, Any], rig: str | None, stages: list[dict[str, Any]],
             failures: list[dict[str, Any]], springs: dict[str, Any] | None,
             calibration: dict[str, Any] | None,
             walks: Mapping[str, dict[str, Any] | None]) -> dict[str, Any]:
    """The whole results document (:mod:`reports.schema`); ``robot`` is the run table's
    summary (:func:`robot_section`), ``identity`` the robot's
    :func:`~pipeline.robot.identity.robot_identity` (the document's ``robot``)."""
    doc: dict[str, Any] = {
        "schema": SCHEMA, "schema_version": SCHEMA_VERSION, "swaylab_version": __version__,
        "robot": dict(identity),
        "verdict": run_verdict({r: (w or {}).get("verdict") for r, w in walks.items()
                                if r in WALK_ROLES}),
        "complete": not failures, "failures": failures,
        "run": {"robot": robot, "payload_kg": float(payload_kg), "logs": logs,
                "springs_input": springs_input, "rig": rig, "stages": stages,
                "thresholds": {"fail_ratio": FAIL_RATIO, "warn_ratio": WARN_RATIO}},
        "springs": springs, "calibration": calibration}
    for role in WALK_ROLES:
        doc[role] = walks.get(role)
    return clean(doc)
