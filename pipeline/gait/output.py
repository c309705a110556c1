"""Serialise a :class:`~pipeline.gait.predict.Prediction`: ``prediction.json`` and one CSV per
approach (the maths never writes files; this module never computes costs).

In: a Prediction and an output directory. Out: the files below, each written to a temporary
name in the same directory and renamed into place.

``prediction.json`` fields (non-finite numbers, e.g. an infinite tolerance where no joint can
saturate, are ``null``; angles in rad unless the key says ``_deg``; ``robot`` is the robot
predicted for, :func:`pipeline.robot.identity.robot_identity`):

* ``swaylab_version``, ``robot``, ``payload_kg``, ``payload_note`` (the default payload is
  calibrated to the thesis' 103 %, and says so), ``thesis_scenario`` (bool); ``scenario``
  (distance_m, face, heading_deg, step_length_m, mu_s, dofs, granularity, force_model (of the
  reference and sway costs), costs_at_sagged_pose, sag_compensation (the plans compensated,
  :mod:`pipeline.gait.sagcomp`), approaches, springs: ``"default"`` or the
  per-leg k_xx/k_yy/k_zz N/m); ``reference_plan`` (n_steps, n_moves, sequence, step_length_m,
  lift_height_m, distance_m, heading_deg); ``thesis_peaks`` (Fig. 6.18; null unless
  ``thesis_scenario``); ``timings_s``; ``warnings`` (approaches with infeasible moves);
  ``payload_capacity`` (per approach asked for: payload_kg at peak 1.0, peak_at_capacity,
  converged, evaluations); ``slope`` (null on flat ground; else the block of
  :mod:`pipeline.gait.slopereport`: angle, uphill heading, chassis, body drop, the NESM of the
  start and its optimum shift, per approach the legs at full extension and per move the reach
  and joint-limit margins, unreachable legs and the friction needed in the slope's frame) and
  ``nesm_optimum_shift_m`` ([x, y] m in {W}, the body shift maximising the start stance's
  NESM; null on flat ground).
* ``approaches.<name>``: ``peak_ratio`` (max over moves of the max torque ratio of the loaded
  legs' joints, 1.0 = saturation), ``peak_move`` / ``peak_label`` / ``peak_step`` /
  ``peak_critical_joint``, ``mu_needed_max`` (largest |f_t|/f_z of a loaded foot, eq. 6.7),
  ``n_infeasible`` (moves without a valid force solution), ``wall_s`` (CPU time of its
  optimisation and evaluation), ``steps`` (sway approaches: per optimisation ``step``, ``leg``,
  ``waypoint``, ``offset`` {dx, dy, dz m; droll, dpitch, dyaw rad}, ``cost_ref``,
  ``cost_opt``, ``status`` optimal|improved|reference, ``reason``, ``nit``, ``nfev``,
  ``wall_s``) and ``moves``: per move ``index``, ``step``, ``kind`` (lift|swing|plant|shift),
  ``leg`` (1-based, null for a shift), ``label`` (thesis shorthand), ``max_ratio``,
  ``critical_joint``, ``body_pose`` {x, y, z m, qx, qy, qz, qw, yaw_deg}, ``loaded`` (L bools),
  ``forces_n`` (L x [f_x, f_y, f_z], ground on robot, {W}), ``ssm_m``,
  ``ssm_conservative_m``, ``nesm_m``, ``mu_needed``, ``tolerances`` (null if not computed, else
  per loaded leg ``legs``, ``fz_critical_n``, ``delta_fz_n``, ``bump_mm``, ``delta_fx_n``,
  ``delta_fy_n``, ``delta_ft_n``, ``offset_mm``, ``slope_deg``, and their minima ``min_*`` with
  the leg that sets them, ch. 5), ``infeasible`` (bool) and ``reason``; with
  ``sag_compensation`` a lift also has ``sag_compensation`` {``state``: ``levelled`` or
  ``before_levelling`` (which of its two states the move's costs are),
  ``levelled_max_ratio``, ``before_levelling_max_ratio``}
  (:func:`pipeline.gait.sagcomp.worst_state_cost`).

CSV ``<approach>.csv``: one row per move with the scalar columns of ``moves`` plus the body
x y z yaw, the per-leg normal forces ``f1z_n..fLz_n`` and the minimum tolerances.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline import __version__
from pipeline.errors import OutputError
from pipeline.fileio.jsonsafe import json_safe
from pipeline.fileio.outputs import atomic_file
from pipeline.gait.evaluate import MoveCost
from pipeline.gait.payload import Capacity
from pipeline.gait.predict import (
    DEMO_PAYLOAD_KG,
    PAYLOAD_NOTE,
    THESIS_PEAKS,
    ApproachResult,
    Prediction,
)
from pipeline.gait.sway import StepOptimum
from pipeline.robot.identity import robot_identity
from pipeline.robot.model import Robot


def _pose(p: np.ndarray) -> dict[str, float]:
    yaw = float(Rotation.from_quat(p[3:]).as_euler("ZYX")[0])
    keys = ("x", "y", "z", "qx", "qy", "qz", "qw")
    return {**{k: float(v) for k, v in zip(keys, p, strict=True)}, "yaw_deg": math.degrees(yaw)}


def _tolerances(m: MoveCost) -> dict[str, Any] | None:
    t = m.tolerances
    if t is None:
        return None
    legs = (np.flatnonzero(m.loaded) + 1).tolist()
    out: dict[str, Any] = {"legs": legs, "fz_critical_n": t.fz_critical_n,
                           "delta_fz_n": t.delta_fz_n, "bump_mm": 1e3 * t.bump_m,
                           "delta_fx_n": t.delta_fx_n, "delta_fy_n": t.delta_fy_n,
                           "delta_ft_n": t.delta_ft_n, "offset_mm": 1e3 * t.offset_m,
                           "slope_deg": np.degrees(t.slope_rad)}
    for key in ("delta_fz_n", "bump_mm", "delta_ft_n", "offset_mm", "slope_deg"):
        vals = np.asarray(out[key], float)
        i = int(np.argmin(vals))
        out[f"min_{key}"] = float(vals[i])
        out[f"min_{key}_leg"] = legs[i]
    return out


def move_dict(m: MoveCost) -> dict[str, Any]:
    """The JSON record of one move (module docstring)."""
    return {"index": m.index, "step": m.step, "kind": m.kind, "leg": m.leg, "label": m.label,
            "max_ratio": m.max_ratio, "critical_joint": m.critical_joint,
            "body_pose": _pose(m.base_pose), "loaded": m.loaded, "forces_n": m.forces_world_n,
            "ssm_m": m.ssm_m, "ssm_conservative_m": m.ssm_conservative_m, "nesm_m": m.nesm_m,
            "mu_needed": m.mu_needed, "tolerances": _tolerances(m), "infeasible": m.infeasible,
            "reason": m.reason,
            **({"sag_compensation": m.extra["sag_compensation"]}
               if "sag_compensation" in m.extra else {})}


def _step_dict(o: StepOptimum) -> dict[str, Any]:
    keys = ("dx", "dy", "dz", "droll", "dpitch", "dyaw")
    return {"step": o.step, "leg": o.leg, "waypoint": o.waypoint,
            "offset": dict(zip(keys, o.offset.tolist(), strict=True)), "cost_ref": o.cost_ref,
            "cost_opt": o.cost_opt, "status": o.status, "reason": o.reason, "nit": o.nit,
            "nfev": o.nfev, "wall_s": o.wall_s}


def approach_dict(a: ApproachResult) -> dict[str, Any]:
    """The JSON record of one approach (module docstring)."""
    pm = a.cost.peak_move
    return {"peak_ratio": a.peak, "peak_move": None if pm is None else pm.index,
            "peak_label": None if pm is None else pm.label,
            "peak_step": None if pm is None else pm.step,
            "peak_critical_joint": None if pm is None else pm.critical_joint,
            "mu_needed_max": a.mu_needed,
            "n_infeasible": sum(1 for m in a.cost.moves if m.infeasible), "wall_s": a.wall_s,
            "steps": [_step_dict(o) for o in a.optima],
            "moves": [move_dict(m) for m in a.cost.moves]}


def capacity_dict(cap: Capacity) -> dict[str, Any]:
    """The JSON record of one payload capacity (:mod:`pipeline.gait.payload`)."""
    return {"payload_kg": cap.payload_kg, "peak_at_capacity": cap.peak_at_capacity,
            "converged": cap.converged,
            "evaluations": [{"payload_kg": m, "peak": p} for m, p in cap.evaluations]}


def prediction_dict(pred: Prediction, capacities: Sequence[Capacity] = (),
                    robot: Robot | None = None) -> dict[str, Any]:
    """The whole ``prediction.json`` document (module docstring); ``robot``: the robot
    predicted for, recorded as ``robot`` (:func:`pipeline.robot.identity.robot_identity`;
    without it only its name)."""

    sc = pred.scenario
    ref = pred.reference
    springs: Any = "default"
    if sc.springs is not None:
        springs = {"k_xx": sc.springs.k_xx_n_per_m, "k_yy": sc.springs.k_yy_n_per_m,
                   "k_zz": sc.springs.k_zz_n_per_m, "model": sc.springs.model}
    doc = {
        "swaylab_version": __version__,
        "robot": {"name": pred.robot_name} if robot is None else robot_identity(robot),
        "payload_kg": sc.payload_kg,
        "payload_note": (PAYLOAD_NOTE if sc.payload_kg == DEMO_PAYLOAD_KG
                         else "payload chosen by the user"),
        "thesis_scenario": pred.is_thesis_scenario,
        "scenario": {"distance_m": sc.distance_m, "face": sc.face,
                     "heading_deg": math.degrees(ref.heading_rad),
                     "step_length_m": ref.step_length_m, "mu_s": sc.mu_s, "dofs": list(sc.dofs),
                     "granularity": sc.granularity, "force_model": sc.cost_force_model,
                     "costs_at_sagged_pose": sc.cost_springs is not None,
                     "sag_compensation": sc.sag_compensation,
                     "approaches": list(sc.approaches), "springs": springs},
        "reference_plan": {"n_steps": ref.n_steps, "n_moves": len(ref.moves),
                           "sequence": list(ref.sequence), "step_length_m": ref.step_length_m,
                           "lift_height_m": ref.lift_height_m, "distance_m": ref.distance_m,
                           "heading_deg": math.degrees(ref.heading_rad)},
        "thesis_peaks": THESIS_PEAKS if pred.is_thesis_scenario else None,
        "timings_s": pred.timings, "warnings": list(pred.warnings),
        "approaches": {n: approach_dict(a) for n, a in pred.approaches.items()},
        "payload_capacity": {c.approach: capacity_dict(c) for c in capacities},
        "slope": pred.slope,
        "nesm_optimum_shift_m": None if pred.slope is None
        else pred.slope["nesm_optimum_shift_m"],
    }
    return json_safe(doc)


def _atomic_write(path: Path, write: Any, mode: str = "w") -> None:
    """``write(fh)`` into a temporary beside ``path``, renamed with the umask's mode
    (:func:`pipeline.fileio.outputs.atomic_file`; removed on failure and on SIGTERM)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_file(path) as tmp, tmp.open(mode, newline="" if "b" not in mode else None
                                            ) as fh:
        write(fh)


def csv_rows(a: ApproachResult) -> list[dict[str, Any]]:
    """Rows of ``<approach>.csv``."""
    rows = []
    for m in a.cost.moves:
        p = _pose(m.base_pose)
        t = _tolerances(m) or {}
        row: dict[str, Any] = {
            "index": m.index, "step": m.step, "kind": m.kind, "leg": m.leg or "",
            "label": m.label, "max_ratio": m.max_ratio, "critical_joint": m.critical_joint,
            "x_m": p["x"], "y_m": p["y"], "z_m": p["z"], "yaw_deg": p["yaw_deg"],
            "ssm_m": m.ssm_m, "ssm_conservative_m": m.ssm_conservative_m, "nesm_m": m.nesm_m,
            "mu_needed": m.mu_needed}
        for k in ("delta_fz_n", "bump_mm", "delta_ft_n", "offset_mm", "slope_deg"):
            row[f"min_{k}"] = t.get(f"min_{k}", "")
        for i, f in enumerate(m.forces_world_n):
            row[f"f{i + 1}z_n"] = f[2]
        row["infeasible"] = m.infeasible
        row["reason"] = m.reason
        rows.append(row)
    return rows


def write_prediction(pred: Prediction, out_dir: str | Path,
                     capacities: Sequence[Capacity] = (), robot: Robot | None = None
                     ) -> list[Path]:
    """Write ``prediction.json`` (with the payload ``capacities`` found, if any) and the CSVs
    into ``out_dir``; return the paths."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"cannot create output directory {out}: {err.strerror}") from err
    doc = prediction_dict(pred, capacities, robot)
    paths = [out / "prediction.json"]
    _atomic_write(paths[0], lambda fh: json.dump(doc, fh, indent=1, allow_nan=False))
    for name, a in pred.approaches.items():
        rows = csv_rows(a)
        path = out / f"{name}.csv"

        def write(fh: Any, rows: list[dict[str, Any]] = rows) -> None:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            for r in rows:
                w.writerow({k: ("" if isinstance(v, float) and not math.isfinite(v) else v)
                            for k, v in r.items()})

        _atomic_write(path, write)
        paths.append(path)
    return paths
