"""A log of several walks in the main job: each walk predicted on its own, the parts joined.

In: an :class:`~pipeline.estimate.Estimate` whose ``segments`` list the continuous walks of
its log, and per walk the planner's prediction (``WalkPrediction.to_dict()`` of
:mod:`pipeline.gait.footfalls`) or why there is none. Out: the per-walk estimates the planner
is given (:func:`walk_parts`), one prediction document over the whole log with its steps
numbered as the estimate numbers them (:func:`joined_prediction`), and the ``segments`` rows
of ``results.json`` (:func:`segment_rows`: each walk with its walking mode, brakes or
sag-compensating, :func:`pipeline.estimate.sagmode.walk_modes`, and the ground it stood on,
the estimate's ``terrain``). Pure: no I/O, no physics.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from pipeline.estimate.sagmode import walk_modes
from pipeline.estimate.segments import segment_estimate


def walk_parts(est: Any) -> list[tuple[int, Any, str | None]]:
    """(step offset, the walk's own Estimate, a note) per segment of ``est`` (one for a whole
    log: ``est`` itself). The planner is given whole steps only: a step the log does not
    hold to its plant (a log cut mid-swing) is left out, and the note says so."""
    segs = list(getattr(est, "segments", ()) or ())
    parts = ([(0, est)] if len(segs) <= 1 else
             [(g.first_step - 1, segment_estimate(est, g)) for g in segs])
    out: list[tuple[int, Any, str | None]] = []
    for off, part in parts:
        whole = tuple(s for s in part.steps
                      if np.isfinite(np.asarray(s.plant_contact_world_m, float)).all())
        cut = [s.step + off for s in part.steps if s not in whole]
        note = None if not cut else (
            f"step {', '.join(str(c) for c in cut)} is not whole (the log ends before its "
            "plant): not predicted")
        out.append((off, part if not cut else dataclasses.replace(part, steps=whole), note))
    return out


def _offset(items: Sequence[Mapping[str, Any]], off: int) -> list[dict[str, Any]]:
    return [{**m, "step": None if m.get("step") is None else int(m["step"]) + off}
            for m in items]


def _min(values: Sequence[Any]) -> Any:
    nums = [v for v in values if isinstance(v, (int, float))]
    return min(nums) if nums else None


def joined_prediction(parts: Sequence[tuple[int, Mapping[str, Any]]]) -> dict[str, Any] | None:
    """One prediction over several walks: per approach the steps and moves of every walk
    (steps offset to the log's numbering, moves re-indexed), the largest peak and friction,
    the infeasible flags end to end, the smallest tolerances and payload capacity (the log's
    weakest walk sets them). None without any part; a single part is returned as it is."""
    if not parts:
        return None
    if len(parts) == 1 and parts[0][0] == 0:
        return dict(parts[0][1])
    out: dict[str, Any] = {**parts[0][1], "approaches": {},
                           "n_steps": sum(int(p.get("n_steps") or 0) for _, p in parts),
                           "warnings": [w for _, p in parts for w in p.get("warnings", [])],
                           "step_schedules": [{**r, "step": int(r["step"]) + off}
                                              for off, p in parts
                                              for r in p.get("step_schedules") or []]}
    priced = [(off, p) for off, p in parts if p.get("approaches")]  # not: no step reachable
    names = [n for n in (priced[0][1]["approaches"] if priced else {})
             if all(n in p["approaches"] for _, p in priced)]
    for name in names:
        apps = [(off, p["approaches"][name]) for off, p in priced]
        moves = [m for off, a in apps for m in _offset(a.get("moves", []), off)]
        for i, m in enumerate(moves):
            m["index"] = i
        peaks = [a.get("peak") for _, a in apps if a.get("peak") is not None]
        fric = [a.get("friction_needed") for _, a in apps if a.get("friction_needed") is not None]
        tols = [a.get("tolerances") or {} for _, a in apps]
        caps = [a.get("capacity") or {} for _, a in apps]
        cap = _min([c.get("payload_kg") for c in caps])
        out["approaches"][name] = {
            **apps[0][1], "peak": max(peaks) if peaks else None,
            "steps": [s for off, a in apps for s in _offset(a.get("steps", []), off)],
            "moves": moves, "friction_needed": max(fric) if fric else None,
            "infeasible": [x for _, a in apps for x in a.get("infeasible", [])],
            "n_infeasible": sum(int(a.get("n_infeasible") or 0) for _, a in apps),
            "tolerances": {k: _min([t.get(k) for t in tols])
                           for k in {k for t in tols for k in t}} or None,
            "capacity": None if cap is None else {**caps[0], "payload_kg": cap}}
    return out


def segment_rows(est: Any, t0_s: float, status: Mapping[int, tuple[str, str | None]]
                 ) -> list[dict[str, Any]]:
    """The ``segments`` of a walk in ``results.json``: index, t_start, t_end (s from the
    walk's t0), reason, first_step, n_steps, the jumps across its start, its
    prediction's status (``status[index]`` = (ok / failed / no step, error)), its ``mode``
    (``mode`` brakes / sag_compensating / unknown, ``lifts``, ``max_dz_m`` and
    ``max_tilt_rad``: the largest change of the chassis height and tilt from a lift's start to
    its end, which decided it, and ``max_dip_m``: the largest height range during a lift)
    and its ``terrain`` (the estimate's, :func:`pipeline.estimate.terrain.terrain_record`;
    null when not known)."""
    rows = []
    segs = list(getattr(est, "segments", ()) or ())
    modes = {int(m["walk"]): m for m in walk_modes(est)} if segs else {}
    for g in segs:
        st, err = status.get(int(g.index), ("ok", None))
        mode = modes.get(int(g.index), {})
        rows.append({"index": int(g.index), "t_start": g.t_start - t0_s,
                     "t_end": g.t_end - t0_s, "reason": g.reason,
                     "first_step": int(g.first_step), "n_steps": int(g.n_steps),
                     "joint_jump_deg": g.joint_jump_deg, "heading_jump_deg": g.heading_jump_deg,
                     "gap_s": g.gap_s, "prediction": {"status": st, "error": err},
                     "mode": {k: mode.get(k) for k in ("mode", "lifts", "max_dz_m",
                                                        "max_tilt_rad", "max_dip_m")},
                     "terrain": getattr(g, "terrain", None)})
    return rows
