"""Comparison tables of a results document: measured vs estimated vs predicted, sway's cut,
thresholds, agreement (pure functions, no I/O; :mod:`reports.write` saves them as CSV).

In: a validated results document (:mod:`reports.schema`). Out: lists of flat row dicts whose
ratios are fractions of tau_max (0.83 = 83 %) and differences in percentage points (pp).

* :func:`step_rows` -- per walk and step: measured (bias-corrected torque sensors), estimated
  (the model at the logged pose), predicted reference and predicted sway (the planner over the
  walk's own footfalls), as thesis Figs. 7.3 and 7.6 compare them;
* :func:`sway_cut_rows` -- per step, what sway brings (thesis §7.4: "step 5: 104.6 % →
  79.2 %"): predicted reference → predicted sway over each walk's footfalls, and, when both
  walks were logged, the reference walk's → the sway walk's estimated and measured peaks;
* :func:`threshold_rows` -- every move, per source, with pass/warn/fail against
  ``run.thresholds`` (a move above 100 % tau_max fails, one above 90 % warns);
* :func:`agreement_rows` / :func:`agreement_summary` -- per step the differences
  measured - estimated and predicted - estimated (the prediction of the walk's own gait).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from reports.schema import WALK_ROLES

SOURCES = ("measured", "estimated", "predicted_reference", "predicted_sway")
"""The four torque-ratio sources of a step, in the order the report shows them."""

OWN_PREDICTION = {"reference": "predicted_reference", "sway": "predicted_sway"}
"""The prediction of the gait a walk executed: the one its estimate should agree with."""

ARROW_COMPARISON = "reference walk → sway walk"
"""How the report and ``sway_cut.csv`` name the logged walks compared step by step."""


def leg_label(doc: Mapping[str, Any], leg: Any) -> str:
    """How the report names leg number ``leg`` (1-based, the robot file's leg order): the
    number, with the robot file's name of the leg after it where that says more than the
    number (``4 (RH)``; ATHLETE's ``leg4`` adds nothing: ``4``); empty for no leg."""
    if leg is None:
        return ""
    robot = doc.get("robot") or {}
    names = robot.get("leg_names") or []
    n = int(leg)
    name = names[n - 1] if 1 <= n <= len(names) else None
    return f"{n} ({name})" if name and name != f"leg{n}" else str(n)


def is_thesis_robot(doc: Mapping[str, Any]) -> bool:
    """Whether ``doc`` is of the shipped ATHLETE, the thesis' robot (a version 2 document,
    which records no robot, was made for it): only then does the report quote ATHLETE's own
    numbers (the Mars Yard peaks, its tires' stiffness)."""
    robot = doc.get("robot")
    return robot is None or bool(robot.get("default"))


def judged_sources(role: str) -> tuple[str, ...]:
    """The sources that describe the ``role`` walk as walked: measured, estimated and the
    prediction of its own gait. The other gait's prediction over the same footfalls is a
    comparison (what that gait would have done), shown but not shaded as the walk's warning
    or failure."""
    return ("measured", "estimated", OWN_PREDICTION[role])


def _says_the_same(a: Mapping[str, Any], b: Mapping[str, Any]) -> bool:
    """Two cuts that read the same in the report (step, leg, peaks to 0.1 %)."""
    def shown(x: Any) -> float:
        return round(100.0 * _num(x), 1)
    return (a["step"], a["leg"]) == (b["step"], b["leg"]) and all(
        shown(a[k]) == shown(b[k]) for k in ("before", "after"))


def highlights(rows: list[dict[str, Any]], doc: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The largest cut of each comparison, for the report's summary: one line per walk's
    predicted cut, merged into one (both walks named) when the walks share their footfalls
    and the lines would say the same; then the logged walks' estimated and measured cuts."""
    out: list[dict[str, Any]] = []
    for role, _walk in walks(doc):
        c = largest_cut(rows, f"predicted over the {role} walk's footfalls")
        if c is None:
            continue
        same = next((o for o in out if o["comparison"].startswith("predicted")
                     and _says_the_same(o, c)), None)
        if same is not None:
            same["comparison"] = (f"predicted over the {same['walks'][0]} walk's and the "
                                  f"{role} walk's footfalls (both read the same)")
            same["walks"].append(role)
        else:
            out.append({**c, "walks": [role]})
    for kind in ("estimated", "measured"):
        c = largest_cut(rows, f"{kind}: {ARROW_COMPARISON}")
        if c is not None:
            out.append({**c, "walks": ["reference", "sway"]})
    return out


def walks(doc: Mapping[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    """``(role, walk)`` for each walk present and estimated, in :data:`WALK_ROLES` order."""
    return [(r, doc[r]) for r in WALK_ROLES if doc.get(r) is not None]


def _num(x: Any) -> float:
    return float(x) if isinstance(x, int | float) and not isinstance(x, bool) else math.nan


def _pp(a: Any, b: Any) -> float | None:
    """100 (a - b) in percentage points, None if either is missing."""
    d = 100.0 * (_num(a) - _num(b))
    return d if math.isfinite(d) else None


def step_rows(doc: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One row per walk and step with the four peaks, the critical joints and the body
    schedule the prediction used (``rule`` / ``logged`` / ``unreachable``) with its reason."""
    rows = []
    for role, walk in walks(doc):
        for s in walk["steps"]:
            rows.append({"walk": role, "step": s["step"], "leg": s["leg"],
                         "t_start": s["t_start"], "t_end": s["t_end"],
                         **{f"{k}_peak": s[f"{k}_peak"] for k in SOURCES},
                         "critical_joint": s["critical_joint"],
                         "critical_joint_measured": s.get("critical_joint_measured"),
                         "critical_joint_predicted_reference":
                             s.get("critical_joint_predicted_reference"),
                         "critical_joint_predicted_sway": s.get("critical_joint_predicted_sway"),
                         "body_schedule": s.get("body_schedule"),
                         "body_schedule_reason": s.get("body_schedule_reason")})
    return rows


def _cut(before: Any, after: Any) -> dict[str, Any]:
    b, a = _num(before), _num(after)
    ok = math.isfinite(a) and math.isfinite(b)
    return {"before": before, "after": after, "cut_pp": 100 * (b - a) if ok else None,
            "cut_rel": (b - a) / b if ok and b > 0 else None}


def sway_cut_rows(doc: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Per step: predicted reference -> predicted sway (per walk) and, with both walks, the
    reference walk's -> the sway walk's estimated and measured peaks (matched by step)."""
    rows = []
    for role, walk in walks(doc):
        for s in walk["steps"]:
            c = _cut(s["predicted_reference_peak"], s["predicted_sway_peak"])
            rows.append({"comparison": f"predicted over the {role} walk's footfalls",
                         "step": s["step"], "leg": s["leg"], **c})
    ref, sway = doc.get("reference"), doc.get("sway")
    if ref is not None and sway is not None:
        by_step = {s["step"]: s for s in sway["steps"]}
        for kind in ("estimated", "measured"):
            for s in ref["steps"]:
                other = by_step.get(s["step"])
                if other is None:
                    continue
                c = _cut(s[f"{kind}_peak"], other[f"{kind}_peak"])
                rows.append({"comparison": f"{kind}: {ARROW_COMPARISON}",
                             "step": s["step"], "leg": s["leg"], **c})
    return rows


def largest_cut(rows: list[dict[str, Any]], comparison: str) -> dict[str, Any] | None:
    """The row of ``comparison`` whose 'before' peak is highest (the thesis quotes step 5,
    the saturating one), or None."""
    cand = [r for r in rows if r["comparison"] == comparison and r["cut_pp"] is not None]
    return max(cand, key=lambda r: _num(r["before"])) if cand else None


def threshold_status(peak: Any, warn: float, fail: float) -> str:
    """``fail`` above the fail ratio, ``warn`` above the warn ratio, ``pass``, or ``n/a``
    (no finite peak)."""
    v = _num(peak)
    if not math.isfinite(v):
        return "n/a"
    return "fail" if v > fail else ("warn" if v > warn else "pass")


def threshold_rows(doc: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Every move of every walk, per source (measured, estimated, each predicted approach
    shown), with ``status`` pass|warn|fail|n/a against the warn and fail ratios."""
    limit = float(doc["run"]["thresholds"]["fail_ratio"])
    warn = float(doc["run"]["thresholds"]["warn_ratio"])
    rows = []

    def add(role: str, source: str, m: Mapping[str, Any], peak: Any, joint: Any) -> None:
        status = threshold_status(peak, warn, limit)
        rows.append({"walk": role, "source": source, "index": m["index"], "step": m["step"],
                     "kind": m["kind"], "leg": m["leg"], "peak": peak,
                     "critical_joint": joint, "status": status})

    for role, walk in walks(doc):
        for m in walk["moves"]:
            add(role, "measured", m, m["measured_peak"], m.get("critical_joint_measured"))
            add(role, "estimated", m, m["estimated_peak"], m["critical_joint"])
        for name, moves in (walk.get("predicted_moves") or {}).items():
            for m in moves:
                add(role, f"predicted_{name}", m, m["peak"], m["critical_joint"])
    return rows


def threshold_summary(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per walk and source: moves checked, moves above the warn ratio (``warned``, the failed
    ones included) and above the fail ratio (``failed``), the highest peak and the status
    (fail if a move failed, else warn if one warned, else pass; n/a without a peak)."""
    out: dict[tuple[str, str], dict[str, Any]] = {}
    for r in rows:
        key = (r["walk"], r["source"])
        s = out.setdefault(key, {"walk": r["walk"], "source": r["source"], "moves": 0,
                                 "warned": 0, "failed": 0, "peak": None, "status": "pass"})
        s["moves"] += 1
        if r["status"] in ("warn", "fail"):
            s["warned"] += 1
            if s["status"] == "pass":
                s["status"] = "warn"
        if r["status"] == "fail":
            s["failed"] += 1
            s["status"] = "fail"
        if math.isfinite(_num(r["peak"])) and (s["peak"] is None or r["peak"] > s["peak"]):
            s["peak"] = r["peak"]
    for s in out.values():
        if s["peak"] is None:
            s["status"] = "n/a"
    return list(out.values())


def agreement_rows(doc: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Per walk and step: measured - estimated and own prediction - estimated, in pp."""
    rows = []
    for role, walk in walks(doc):
        own = OWN_PREDICTION[role]
        for s in walk["steps"]:
            rows.append({"walk": role, "step": s["step"], "leg": s["leg"],
                         "measured_peak": s["measured_peak"],
                         "estimated_peak": s["estimated_peak"],
                         "predicted_peak": s[f"{own}_peak"],
                         "measured_minus_estimated_pp": _pp(s["measured_peak"],
                                                            s["estimated_peak"]),
                         "predicted_minus_estimated_pp": _pp(s[f"{own}_peak"],
                                                             s["estimated_peak"])})
    return rows


def agreement_summary(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per walk and difference: steps compared, mean, RMS and largest |difference| (pp) with
    its step."""
    out = []
    for role in WALK_ROLES:
        mine = [r for r in rows if r["walk"] == role]
        for key, label in (("measured_minus_estimated_pp", "measured - estimated"),
                           ("predicted_minus_estimated_pp", "predicted - estimated")):
            vals = [(r[key], r["step"]) for r in mine if r[key] is not None]
            if not vals:
                continue
            d = [v for v, _ in vals]
            worst = max(vals, key=lambda p: abs(p[0]))
            out.append({"walk": role, "difference": label, "steps": len(d),
                        "mean_pp": sum(d) / len(d),
                        "rms_pp": math.sqrt(sum(v * v for v in d) / len(d)),
                        "max_abs_pp": abs(worst[0]), "max_step": worst[1],
                        "max_signed_pp": worst[0]})
    return out


def move_rows(doc: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Per walk and logged move: measured and estimated peaks, and the predicted reference and
    sway peaks of the planner's move of the same step, kind and leg (first unmatched one)."""
    rows = []
    for role, walk in walks(doc):
        pools: dict[str, dict[tuple[Any, Any, Any], list[Mapping[str, Any]]]] = {}
        for name, moves in (walk.get("predicted_moves") or {}).items():
            pool = pools.setdefault(name, {})
            for m in moves:
                pool.setdefault((m["step"], m["kind"], m["leg"]), []).append(m)
        for m in walk["moves"]:
            row = {"walk": role, "index": m["index"], "step": m["step"], "kind": m["kind"],
                   "leg": m["leg"], "t_start": m["t_start"], "t_end": m["t_end"],
                   "measured_peak": m["measured_peak"], "estimated_peak": m["estimated_peak"],
                   "critical_joint": m["critical_joint"],
                   "critical_joint_measured": m.get("critical_joint_measured")}
            for name in ("reference", "sway"):
                cand = pools.get(name, {}).get((m["step"], m["kind"], m["leg"]), [])
                hit = cand.pop(0) if cand else None
                row[f"predicted_{name}_peak"] = None if hit is None else hit["peak"]
                row[f"critical_joint_predicted_{name}"] = (None if hit is None
                                                           else hit["critical_joint"])
            rows.append(row)
    return rows
