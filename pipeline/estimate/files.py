"""Writing and reading an :class:`~pipeline.estimate.container.Estimate` as six files.

In: an Estimate and an output directory. Out (the directory is built in a temporary
sibling and swapped in only once complete, :class:`~pipeline.fileio.outputs.OutputDir`):

- ``estimate.npz``: every per-sample array under its Estimate name (the truth sidecar's
  ``t``, ``base_pose``, ``q``, ``forces``, ``in_contact``, ``tau``, ``tau_ratio`` among
  them, plus ``tau_measured``, ``tau_ratio_measured``, ``effort_bias``, ``valid`` ...) and
  ``joint_names``;
- ``estimate.parquet``: one row per sample, flat pandas-friendly columns (``t``, ``valid``,
  ``x`` .. ``qw``, ``f{leg}_x`` .., ``in_contact_{leg}``, ``lift_{leg}``, and per joint
  ``q__{joint}``, ``tau__{joint}``, ``tau_ratio__{joint}``, ``tau_measured__{joint}``,
  ``tau_ratio_measured__{joint}``);
- ``moves.csv``: ``index,kind,leg,step,t_start,t_end,peak_tau_ratio,critical_joint,
  peak_tau_ratio_measured`` (times on the ``t`` clock, ratios as fractions);
- ``footfalls.csv``: ``leg,step,t_down,t_up,ground_z_m,ground_z_sigma_m,x_m,y_m,k_zz,
  k_zz_sigma,ground`` (one row per stance of a foot:
  :class:`~pipeline.estimate.container.EstimatedFootfall`'s fields; a stiffness not learned
  is an empty cell, its ground ``unknown``);
- ``slips.csv``: ``leg,t_start,t_end,distance_m,dx_m,dy_m,threshold_m`` (one row per slide
  of a loaded foot: :class:`~pipeline.estimate.container.EstimatedSlip`);
- ``estimate.json``: :meth:`Estimate.to_dict` (springs, payload, bias table with sigma,
  flags, warnings, ingest metadata, moves, steps, footfalls, segments (the continuous walks
  of the log), version) and ``walk_modes`` (per walk the walking mode, brakes or
  sag-compensating, :func:`pipeline.estimate.sagmode.walk_modes`; derived, not read back).

:func:`read_estimate` reads the npz and the json back into an equal Estimate.
"""

from __future__ import annotations

import csv
import dataclasses
import json
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.estimate.container import (
    Estimate,
    EstimatedFootfall,
    EstimatedMove,
    EstimatedSegment,
    EstimatedSlip,
    EstimatedStep,
)
from pipeline.estimate.errors import EstimateFileError
from pipeline.estimate.sagmode import walk_modes
from pipeline.fileio.jsonsafe import json_safe
from pipeline.fileio.outputs import OutputDir
from pipeline.fileio.springs_file import springs_from_json

NPZ, PARQUET, MOVES_CSV, JSON = "estimate.npz", "estimate.parquet", "moves.csv", "estimate.json"
FOOTFALLS_CSV = "footfalls.csv"
SLIPS_CSV = "slips.csv"
FILES = (NPZ, PARQUET, MOVES_CSV, FOOTFALLS_CSV, SLIPS_CSV, JSON)
FOOTFALL_COLUMNS = tuple(f.name for f in dataclasses.fields(EstimatedFootfall))
SLIP_COLUMNS = tuple(f.name for f in dataclasses.fields(EstimatedSlip))
SEGMENT_FIELDS = tuple(f.name for f in dataclasses.fields(EstimatedSegment))
PER_SAMPLE = ("t", "valid", "still", "base_pose", "critical_joint", "max_tau_ratio",
              "max_tau_ratio_measured", "tilt_disagreement_rad", "forces", "in_contact",
              "lift_m", "q", "tau", "tau_ratio", "tau_measured", "tau_ratio_measured")
"""The Estimate arrays that make up ``estimate.parquet``."""
MOVES_COLUMNS = ("index", "kind", "leg", "step", "t_start", "t_end", "peak_tau_ratio",
                 "critical_joint", "peak_tau_ratio_measured")
ARRAYS = ("t", "base_pose", "base_pose_presag", "q", "forces", "forces_pinv", "in_contact",
          "lift_m", "tau", "tau_ratio", "max_tau_ratio", "critical_joint", "tau_measured",
          "tau_ratio_measured", "max_tau_ratio_measured", "effort_bias", "effort_bias_sigma",
          "valid", "tilt_disagreement_rad", "tilt_flagged", "still", "attitude_from_imu",
          "initial_contacts_world_m")


def sample_columns(arrays: Mapping[str, np.ndarray], names: tuple[str, ...]
                   ) -> dict[str, np.ndarray]:
    """Column name -> (n,) array of ``estimate.parquet`` from per-sample arrays named as the
    Estimate's fields (rows already selected)."""
    cols: dict[str, np.ndarray] = {"t": np.asarray(arrays["t"]),
                                   "valid": np.asarray(arrays["valid"]),
                                   "still": np.asarray(arrays["still"])}
    pose = np.asarray(arrays["base_pose"])
    for k, name in enumerate(("x", "y", "z", "qx", "qy", "qz", "qw")):
        cols[name] = pose[:, k]
    crit = np.asarray(arrays["critical_joint"])
    cols["max_tau_ratio"] = np.asarray(arrays["max_tau_ratio"])
    cols["critical_joint"] = np.array([names[i] if i >= 0 else "" for i in crit], dtype=object)
    cols["max_tau_ratio_measured"] = np.asarray(arrays["max_tau_ratio_measured"])
    cols["tilt_disagreement_rad"] = np.asarray(arrays["tilt_disagreement_rad"])
    forces, contact, lift = (np.asarray(arrays[k]) for k in ("forces", "in_contact", "lift_m"))
    for leg in range(forces.shape[1]):
        for k, ax in enumerate("xyz"):
            cols[f"f{leg + 1}_{ax}"] = forces[:, leg, k]
        cols[f"in_contact_{leg + 1}"] = contact[:, leg]
        cols[f"lift_{leg + 1}"] = lift[:, leg]
    for prefix in ("q", "tau", "tau_ratio", "tau_measured", "tau_ratio_measured"):
        arr = np.asarray(arrays[prefix])
        for j, name in enumerate(names):
            cols[f"{prefix}__{name}"] = arr[:, j]
    return cols


def sample_table(est: Estimate, rows: slice | None = None) -> Any:
    """The per-sample pandas DataFrame of ``estimate.parquet`` (``rows`` of it)."""
    import pandas as pd

    sl = rows if rows is not None else slice(None)
    arrays = {k: getattr(est, k)[sl] for k in PER_SAMPLE}
    return pd.DataFrame(sample_columns(arrays, est.joint_names))


def write_estimate_files(est: Estimate, directory: str | Path) -> list[Path]:
    """Write the six files into an existing ``directory`` (for a caller that builds its
    own output directory, e.g. ``swaylab run``); returns their paths. No atomicity here:
    :func:`write_estimate` builds them in a temporary directory swapped in at the end."""
    d = Path(directory)
    arrays = {k: np.asarray(getattr(est, k)) for k in ARRAYS}
    arrays["joint_names"] = np.array(est.joint_names)
    with (d / NPZ).open("wb") as fh:
        np.savez(fh, **arrays)  # type: ignore[arg-type]
    sample_table(est).to_parquet(d / PARQUET, index=False)
    write_summary_files(est, d)
    return [d / name for name in FILES]


def write_summary_files(est: Estimate, directory: Path) -> None:
    """``moves.csv``, ``footfalls.csv`` and ``estimate.json`` of ``est`` into ``directory``."""
    with (directory / MOVES_CSV).open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(MOVES_COLUMNS)
        for m in est.moves:
            w.writerow([m.index, m.kind, m.leg, m.step, repr(m.t_start), repr(m.t_end),
                        repr(m.peak_tau_ratio), m.critical_joint,
                        repr(m.peak_tau_ratio_measured)])
    for name, columns, rows in ((FOOTFALLS_CSV, FOOTFALL_COLUMNS, est.footfalls),
                                (SLIPS_CSV, SLIP_COLUMNS, est.slips)):
        with (directory / name).open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(columns)
            for r in rows:
                w.writerow([_cell(getattr(r, c)) for c in columns])
    doc = est.to_dict()
    doc["walk_modes"] = json_safe(walk_modes(est))  # derived, not read back
    (directory / JSON).write_text(json.dumps(doc, indent=1, allow_nan=False),
                                  encoding="utf-8")


def _cell(v: Any) -> Any:
    """A CSV cell: floats exactly (repr), NaN as an empty cell (not learned)."""
    if isinstance(v, float):
        return "" if v != v else repr(v)
    return v


def write_estimate(est: Estimate, out_dir: str | Path, *, overwrite: bool = False,
                   inputs: Iterable[str | Path] = ()) -> list[Path]:
    """Write the six files as the directory ``out_dir`` (module docstring), atomically: it
    is built beside the target and swapped in when complete (:class:`OutputDir`); an
    existing estimate directory is replaced only with ``overwrite``, and never one that holds
    an input or that ``swaylab estimate`` did not make. Returns the final paths."""
    out = Path(out_dir)
    try:
        with OutputDir(out, command="estimate", overwrite=overwrite, inputs=inputs,
                       settings={"springs_source": est.springs_source,
                                 "payload_kg": est.payload_kg}) as od:
            write_estimate_files(est, od.path)
    except OSError as err:
        raise EstimateFileError(f"cannot write the estimate into {out}: {err}") from err
    return [out / name for name in FILES]


def read_estimate(out_dir: str | Path) -> Estimate:
    """Read ``estimate.npz`` and ``estimate.json`` of ``out_dir`` back into an Estimate."""
    out = Path(out_dir)
    try:
        with np.load(out / NPZ, allow_pickle=False) as z:
            arrays = {k: z[k] for k in ARRAYS}
            names = tuple(str(s) for s in z["joint_names"])
        meta = json.loads((out / JSON).read_text(encoding="utf-8"))
    except (OSError, KeyError, ValueError) as err:
        raise EstimateFileError(f"cannot read an estimate from {out}: {err}; write it with "
                                "swaylab estimate LOG -o DIR") from err
    moves = tuple(EstimatedMove(**_nan(m)) for m in meta["moves"])
    steps = tuple(EstimatedStep(**{**_nan(s), **{
        k: np.asarray(_nan_list(s[k]), float)
        for k in ("lift_contact_world_m", "plant_contact_world_m", "base_pose_at_lift")}})
        for s in meta["steps"])
    footfalls = tuple(_footfall(f) for f in meta.get("footfalls", []))
    segments = tuple(EstimatedSegment(**{k: v for k, v in g.items() if k in SEGMENT_FIELDS})
                     for g in meta.get("segments", []))
    xyz = meta.get("payload_xyz_m")
    return Estimate(
        **arrays, joint_names=names, moves=moves, steps=steps,
        springs=springs_from_json(meta["springs"], source=str(out / JSON)),
        springs_source=meta["springs_source"],
        payload_kg=float(meta["payload_kg"]),
        payload_xyz_m=None if xyz is None else np.asarray(xyz, float),
        flagged_sensors=list(meta["flagged_sensors"]), warnings=list(meta["warnings"]),
        ingest=dict(meta["ingest"]), attitude_source=meta["attitude_source"],
        yaw_drift_rad_s=meta.get("yaw_drift_rad_s"),
        sensors_judged=bool(meta.get("sensors_judged", True)),
        noise=dict(meta.get("noise") or {}),
        imu_mounting=dict(meta.get("imu_mounting") or {}), footfalls=footfalls,
        segments=segments, robot=dict(meta.get("robot") or {}), slips=tuple(
            EstimatedSlip(**{k: v for k, v in d.items() if k in SLIP_COLUMNS})
            for d in meta.get("slips", [])))


def _nan(d: dict[str, Any]) -> dict[str, Any]:
    """JSON None back to NaN for the float fields of a move/step dict."""
    out = dict(d)
    for k in ("t_start", "t_end", "peak_tau_ratio", "peak_tau_ratio_measured"):
        if k in out and out[k] is None:
            out[k] = float("nan")
    return out


def _footfall(d: dict[str, Any]) -> EstimatedFootfall:
    """A footfall of ``estimate.json`` (JSON None back to NaN; unknown keys ignored)."""
    kinds = {f.name: f.type for f in dataclasses.fields(EstimatedFootfall)}
    values: dict[str, Any] = {k: (int(v) if kinds[k] in ("int", int) else
                                  str(v) if kinds[k] in ("str", str) else
                                  float("nan") if v is None else float(v))
                              for k, v in d.items() if k in kinds}
    return EstimatedFootfall(**values)


def _nan_list(v: list[Any]) -> list[float]:
    return [float("nan") if x is None else float(x) for x in v]
