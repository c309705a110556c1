"""The verdict of a run: PASS / WARN / FAIL per walk and overall, from its torque ratios.

In: a walk section of the results document (:func:`pipeline.job.results.walk_section`: its
``moves`` and ``steps`` with measured and estimated peaks, fractions of tau_max) and the warn
and fail ratios. Out: ``{"level", "reason", "basis", "measured", "estimated"}`` per walk, the run's
``{"level", "walks", "reason", "basis"}`` (the worst walk), and the one line that
``swaylab run`` ends with.

The rule (thesis §7.3-7.4: a joint saturates at 100 % of tau_max; steady-state peaks above
90 % are the ones sway exists to cut): over every logged move and step of the walk (the
numbers the report's tables show), the measured peak (bias-corrected torque sensors) and the
estimated peak (the model at the logged pose):

* FAIL if either exceeds the fail ratio (1.0), WARN if either exceeds the warn ratio (0.9),
  else PASS;
* NO DATA when the walk was not estimated (its ingest or estimate failed) or no move has a
  finite peak: a walk without numbers never passes.

Levels rank PASS < WARN < NO DATA < FAIL; the run's verdict is its worst walk (NO DATA when
no walk was given). Predictions are not part of the verdict: they say what a gait would do,
the verdict what the robot did.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

LEVELS = ("PASS", "WARN", "NO DATA", "FAIL")
"""Verdict levels, best first (the order :func:`run_verdict` ranks them in)."""

SOURCES = {"measured": ("measured_peak", "critical_joint_measured"),
           "estimated": ("estimated_peak", "critical_joint")}
"""Verdict source -> (peak key, critical-joint key) of a move."""

BASIS = ("the highest torque ratio of every logged move and step, measured (bias-corrected "
         "torque sensors) and estimated (the model at the logged pose): FAIL above the fail "
         "ratio, WARN above the warn ratio, else PASS; NO DATA without an estimate")


def _finite(x: Any) -> float | None:
    if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
        return None
    return float(x)


def source_peak(moves: list[Mapping[str, Any]], steps: list[Mapping[str, Any]], source: str
                ) -> dict[str, Any] | None:
    """The highest finite peak of ``source`` over ``moves`` and ``steps``: ``{peak, step,
    joint, kind, move}`` (fraction of tau_max, step number or None for a shift outside any
    step, the critical joint, the move kind and index; kind ``"step"`` and move None when a
    step's window holds a higher peak than its moves), or None when none has one."""
    key, joint = SOURCES[source]
    best: dict[str, Any] | None = None
    rows = [(m, m.get("kind"), m.get("index")) for m in moves] + [(s, "step", None)
                                                                    for s in steps]
    for row, kind, index in rows:
        v = _finite(row.get(key))
        if v is not None and (best is None or v > best["peak"]):
            best = {"peak": v, "step": row.get("step"), "joint": row.get(joint),
                    "kind": kind, "move": index}
    return best


def _pct(x: float) -> str:
    return f"{100.0 * x:.1f} %"


def walk_verdict(walk: Mapping[str, Any], *, warn_ratio: float, fail_ratio: float
                 ) -> dict[str, Any]:
    """The verdict of one walk section (module docstring)."""
    out: dict[str, Any] = {"level": "NO DATA", "reason": "", "basis": BASIS,
                           "measured": None, "estimated": None}
    if walk.get("status") == "failed":
        out["reason"] = f"no estimate: {walk.get('error') or 'the walk failed'}"
        return out
    moves, steps = list(walk.get("moves") or []), list(walk.get("steps") or [])
    for source in SOURCES:
        out[source] = source_peak(moves, steps, source)
    found = {s: p for s in SOURCES if (p := out[s]) is not None}
    if not found:
        out["reason"] = "no move has a finite torque ratio"
        return out
    worst_source, worst = max(found.items(), key=lambda sp: sp[1]["peak"])
    level = ("FAIL" if worst["peak"] > fail_ratio else
             "WARN" if worst["peak"] > warn_ratio else "PASS")
    limit = {"FAIL": f"> {_pct(fail_ratio)} (fail)", "WARN": f"> {_pct(warn_ratio)} (warn)",
             "PASS": f"<= {_pct(warn_ratio)} (warn)"}[level]
    reason = f"{worst_source} peak {_pct(worst['peak'])} {limit}"
    if len(found) < len(SOURCES):
        reason += f"; no {' or '.join(s for s in SOURCES if s not in found)} torque ratios"
    out.update(level=level, reason=reason)
    return out


def run_verdict(walk_verdicts: Mapping[str, Mapping[str, Any] | None]) -> dict[str, Any]:
    """The run's verdict: the worst of the walks' (``role -> verdict``, None = not given)."""
    given = {r: v for r, v in walk_verdicts.items() if v is not None}
    if not given:
        return {"level": "NO DATA", "walks": {}, "reason": "no walk was given", "basis": BASIS}
    role, worst = max(given.items(), key=lambda rv: LEVELS.index(rv[1]["level"]))
    return {"level": worst["level"], "walks": {r: v["level"] for r, v in given.items()},
            "reason": f"{role}: {worst['reason']}", "basis": BASIS}


def _where(p: Mapping[str, Any] | None) -> str:
    if p is None:
        return "—"
    at = f"step {p['step']}" if p.get("step") is not None else f"{p.get('kind') or 'move'}"
    joint = f" ({p['joint']})" if p.get("joint") else ""
    return f"{_pct(p['peak'])} at {at}{joint}"


def verdict_line(doc: Mapping[str, Any], roles: tuple[str, ...]) -> str:
    """``verdict: WARN — reference: measured 94.7 % at step 5 (leg5_knee_pitch), estimated
    93.1 % at step 5 (...); sway: ...``: the run's verdict and each walk's peaks."""
    parts = []
    for role in roles:
        walk = doc.get(role)
        if walk is None:
            continue
        v = walk["verdict"]
        if v["level"] == "NO DATA":
            parts.append(f"{role}: NO DATA ({v['reason']})")
            continue
        parts.append(f"{role}: {v['level']}, measured {_where(v['measured'])}, "
                     f"estimated {_where(v['estimated'])}")
    return f"verdict: {doc['verdict']['level']} — " + "; ".join(parts or ["no walk"])
