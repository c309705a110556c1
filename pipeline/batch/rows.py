"""One row of the batch results table per log: what was found, and how clean the log was.

In: the log's ingest metadata (``IngestMetadata.to_dict()``) and its
:class:`~pipeline.estimate.Estimate`, or the error that stopped it. Out: a plain dict with the
columns of :data:`COLUMNS` (JSON-ready; missing numbers are NaN in memory, None in JSON).

Columns (ratios are |tau / tau_max|, dimensionless; times in s):

- ``log`` absolute path; ``robot`` the name of the robot it was estimated for (``--robot``);
  ``folder`` its folder under ``DIR/logs``; ``status`` ``ok`` or
  ``error``; ``error`` the one-line message and ``error_type`` the error's class ("" when ok);
  ``duration_s`` wall time of ingest + estimate on the worker; ``format`` as ingest detected it;
  ``log_duration_s`` joint-state time span; ``samples`` / ``valid_samples`` joint-state samples
  (all / estimated); ``steps`` / ``moves`` found in the data; ``run_kind`` ``walk``,
  ``calibration`` or ``stationary`` (:mod:`pipeline.batch.runkind`; "" for an error);
  ``flagged_sensors`` torque sensors the estimate flagged (only stuck ones on the default
  springs, ``sensors_judged`` False).
- ``peak_tau_ratio``, ``peak_move`` (index, -1 if none), ``peak_move_label`` (``lift 6 (step
  5)``), ``peak_joint``: the estimated peak (statics), and the same ``*_measured`` from the
  bias-corrected torque sensors.
- Data quality, from ingest: ``dropped``, ``duplicates``, ``out_of_order``, ``clock_jumps``,
  ``merged_partial``, ``nan_samples``, ``missing_joint_samples`` (each summed over topics or
  joints), ``gaps``, ``lost_ranges``, ``salvaged_ranges`` (counts of time ranges),
  ``imu_samples_outside``, ``warnings`` (ingest warnings).
- ``content_hash``: SHA-256 of the log's bytes (what a rerun compares).

The peak of a log is taken over its moves (the largest ``peak_tau_ratio`` of any move, the
move's index, label and critical joint); a log without moves (standing still) takes the
largest ``max_tau_ratio`` over valid samples and its critical joint, with move -1.
The measured peak is the same from the bias-corrected torque sensors.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pipeline.estimate import Estimate
from pipeline.fileio.jsonsafe import json_safe

OK = "ok"
ERROR = "error"

QUALITY_COUNTS: tuple[str, ...] = (
    "dropped", "duplicates", "out_of_order", "clock_jumps", "merged_partial", "nan_samples",
    "missing_joint_samples")
"""Per-topic (or per-joint) counters of ``IngestMetadata``, each summed into one column."""

COLUMNS: tuple[str, ...] = (
    "log", "robot", "folder", "status", "error", "error_type", "duration_s", "format",
    "log_duration_s",
    "samples", "valid_samples", "steps", "moves", "run_kind",
    "peak_tau_ratio", "peak_move", "peak_move_label", "peak_joint",
    "peak_tau_ratio_measured", "peak_move_measured", "peak_move_label_measured",
    "peak_joint_measured", "flagged_sensors", "sensors_judged",
    *QUALITY_COUNTS, "gaps", "lost_ranges", "salvaged_ranges", "imu_samples_outside",
    "warnings", "content_hash",
)
"""Column order of ``results.parquet`` / ``results.csv``."""

_FLOATS = ("duration_s", "log_duration_s", "peak_tau_ratio", "peak_tau_ratio_measured")
_STRINGS = ("log", "robot", "folder", "status", "error", "error_type", "format", "run_kind",
            "peak_move_label", "peak_joint", "peak_move_label_measured", "peak_joint_measured",
            "content_hash")


def empty_row(log: str, folder: str, content_hash: str) -> dict[str, Any]:
    """A row with every column: strings "", floats NaN, counts 0, moves -1."""
    row: dict[str, Any] = {}
    for col in COLUMNS:
        if col in _FLOATS:
            row[col] = math.nan
        elif col in _STRINGS:
            row[col] = ""
        elif col in ("peak_move", "peak_move_measured"):
            row[col] = -1
        else:
            row[col] = 0
    row.update(log=log, folder=folder, content_hash=content_hash, sensors_judged=False)
    return row


def error_row(log: str, folder: str, content_hash: str, err: BaseException,
              duration_s: float = math.nan, message: str | None = None) -> dict[str, Any]:
    """The row of a log that failed: status ``error``, the error's one-line message and type."""
    row = empty_row(log, folder, content_hash)
    text = message if message is not None else str(err)
    row.update(status=ERROR, error=" ".join(text.split()) or type(err).__name__,
               error_type=type(err).__name__, duration_s=float(duration_s))
    return row


def quality_counts(ingest_meta: dict[str, Any]) -> dict[str, int]:
    """Ingest's data-quality counters summed over topics/joints, plus list lengths."""
    out: dict[str, int] = {}
    for key in QUALITY_COUNTS:
        value = ingest_meta.get(key) or {}
        out[key] = int(sum(int(v) for v in value.values())) if isinstance(value, dict) else 0
    out["gaps"] = len(ingest_meta.get("gaps") or [])
    out["lost_ranges"] = len(ingest_meta.get("lost") or [])
    out["salvaged_ranges"] = len(ingest_meta.get("salvaged") or [])
    out["imu_samples_outside"] = int(ingest_meta.get("imu_samples_outside") or 0)
    out["warnings"] = len(ingest_meta.get("warnings") or [])
    return out


def move_label(kind: str, leg: int, step: int) -> str:
    """``lift 6 (step 5)``; a shift has no leg: ``shift (step 5)``."""
    what = kind if kind == "shift" or leg <= 0 else f"{kind} {leg}"
    return f"{what} (step {step})" if step > 0 else what


def _finite(x: float) -> float:
    return float(x) if np.isfinite(x) else math.nan


def peaks(est: Estimate) -> dict[str, Any]:
    """The peak columns (estimated and measured) of ``est`` (see the module docstring)."""
    out: dict[str, Any] = {}
    for suffix, attr, joint_attr, per_sample in (
            ("", "peak_tau_ratio", "critical_joint", est.max_tau_ratio),
            ("_measured", "peak_tau_ratio_measured", "critical_joint_measured",
             est.max_tau_ratio_measured)):
        values = np.array([getattr(m, attr) for m in est.moves], dtype=float)
        if values.size and np.isfinite(values).any():
            k = int(np.nanargmax(values))
            move = est.moves[k]
            out.update({f"peak_tau_ratio{suffix}": _finite(values[k]),
                        f"peak_move{suffix}": int(move.index),
                        f"peak_move_label{suffix}": move_label(move.kind, move.leg, move.step),
                        f"peak_joint{suffix}": str(getattr(move, joint_attr))})
            continue
        ok = est.valid & np.isfinite(per_sample)
        out.update({f"peak_move{suffix}": -1, f"peak_move_label{suffix}": "",
                    f"peak_tau_ratio{suffix}": math.nan, f"peak_joint{suffix}": ""})
        if ok.any():
            i = int(np.argmax(np.where(ok, per_sample, -np.inf)))
            out[f"peak_tau_ratio{suffix}"] = float(per_sample[i])
            if not suffix and est.critical_joint[i] >= 0:
                out["peak_joint"] = est.joint_names[int(est.critical_joint[i])]
    return out


def ok_row(log: str, folder: str, content_hash: str, est: Estimate, ingest_meta: dict[str, Any],
           duration_s: float, run_kind: str = "walk") -> dict[str, Any]:
    """The row of a log estimated successfully (``run_kind``: :mod:`pipeline.batch.runkind`)."""
    row = empty_row(log, folder, content_hash)
    span = ingest_meta.get("duration_s")
    row.update(status=OK, duration_s=float(duration_s), format=str(ingest_meta.get("format", "")),
               log_duration_s=float(span) if isinstance(span, int | float) else math.nan,
               samples=len(est), valid_samples=int(np.count_nonzero(est.valid)),
               steps=len(est.steps), moves=len(est.moves),
               run_kind=run_kind, flagged_sensors=len(est.flagged_sensors),
               sensors_judged=bool(est.sensors_judged))
    row.update(peaks(est))
    row.update(quality_counts(ingest_meta))
    return row


def json_row(row: dict[str, Any]) -> dict[str, Any]:
    """``row`` with NaN as None (for row.json): :func:`pipeline.fileio.jsonsafe.json_safe`."""
    return dict(json_safe(row))


def row_from_json(data: dict[str, Any]) -> dict[str, Any]:
    """Inverse of :func:`json_row`: every column present, None floats back to NaN.

    Raises:
        KeyError: a column is missing (an unreadable or older row file: recompute the log).
    """
    row = {col: data[col] for col in COLUMNS}
    for col in _FLOATS:
        if row[col] is None:
            row[col] = math.nan
    return row
