"""Hand-built results documents for the report tests: every number is chosen here, so the
rendered HTML and PDF can be checked against it (none comes from the code under test)."""

from __future__ import annotations

import copy
from typing import Any

EVIL = "<script>alert('x')</script>"
JOINTS = [f"leg{i}_{j}" for i in range(1, 7) for j in ("hip_yaw", "hip_pitch", "knee_pitch",
                                                         "knee_roll", "ankle_pitch",
                                                         "ankle_roll")]

# per step: (leg, measured, estimated, predicted reference, predicted sway)
REFERENCE_STEPS = [(6, 0.871, 0.862, 0.905, 0.611), (5, 0.803, 0.797, 0.842, 0.574),
                   (4, 0.776, 0.781, 0.815, 0.655), (1, 0.846, 0.838, 0.867, 0.648),
                   (2, 1.046, 1.031, 1.062, 0.792)]
SWAY_STEPS = [(6, 0.552, 0.547, 0.905, 0.598), (5, 0.533, 0.526, 0.842, 0.569),
              (4, 0.671, 0.668, 0.815, 0.662), (1, 0.655, 0.649, 0.867, 0.651),
              (2, 0.801, 0.795, 1.062, 0.789)]


def _walk(name: str, steps: list[tuple[int, float, float, float, float]],
          flagged: list[str], warning: str) -> dict[str, Any]:
    srows, moves, pref, psway = [], [], [], []
    t = 1.0
    for k, (leg, meas, est, pr, ps) in enumerate(steps, start=1):
        srows.append({"step": k, "leg": leg, "t_start": t, "t_end": t + 6.0,
                      "measured_peak": meas, "estimated_peak": est,
                      "predicted_reference_peak": pr, "predicted_sway_peak": ps,
                      "critical_joint": f"leg{(leg % 6) + 1}_knee_pitch",
                      "critical_joint_measured": f"leg{(leg % 6) + 1}_knee_pitch",
                      "critical_joint_predicted_reference": f"leg{(leg % 6) + 1}_hip_pitch",
                      "critical_joint_predicted_sway": f"leg{(leg % 6) + 1}_hip_pitch"})
        for j, (kind, frac) in enumerate((("lift", 0.9), ("swing", 1.0), ("plant", 0.95),
                                          ("shift", 0.7))):
            idx = 4 * (k - 1) + j
            mv = {"index": idx, "kind": kind, "leg": None if kind == "shift" else leg,
                  "step": k, "t_start": t + 1.5 * j, "t_end": t + 1.5 * (j + 1)}
            moves.append({**mv, "measured_peak": round(meas * frac, 4),
                          "estimated_peak": round(est * frac, 4),
                          "critical_joint": f"leg{(leg % 6) + 1}_knee_pitch",
                          "critical_joint_measured": f"leg{(leg % 6) + 1}_knee_pitch"})
            pref.append({"index": idx, "kind": kind, "leg": mv["leg"], "step": k,
                         "peak": round(pr * frac, 4), "critical_joint": "leg1_hip_pitch"})
            psway.append({"index": idx, "kind": kind, "leg": mv["leg"], "step": k,
                          "peak": round(ps * frac, 4), "critical_joint": "leg2_hip_pitch"})
        t += 6.0
    n = 60
    series = {"t": [1.0 + 0.5 * i for i in range(n)],
              "estimated_max_ratio": [0.5 + 0.005 * i for i in range(n)],
              "measured_max_ratio": [0.51 + 0.005 * i for i in range(n)]}
    apps = [("reference", 1.062, 5), ("sway", 0.792, 5), ("tangential_lp", 0.641, 5),
            ("full_lp", 0.502, 4), ("sway_tangential_lp", 0.483, 5), ("sway_full_lp", 0.447, 2)]
    approaches = [{"name": a, "peak": p, "peak_step": st, "critical_joint": "leg3_knee_pitch",
                   "friction_needed": 0.31 + 0.1 * i, "n_infeasible": 0,
                   "payload_capacity_kg": 120.0 + 50 * i if i < 2 else None,
                   "tolerances": {"bump_mm": 12.5 + i, "offset_mm": 8.25, "slope_deg": 7.1,
                                  "delta_fz_n": 431.0, "delta_ft_n": 276.0}}
                  for i, (a, p, st) in enumerate(apps)]
    peaks = {"measured": max(s[1] for s in steps), "estimated": max(s[2] for s in steps),
             "predicted_reference": max(s[3] for s in steps),
             "predicted_sway": max(s[4] for s in steps)}
    return {"log": name, "status": "ok", "error": None, "steps": srows, "moves": moves,
            "predicted_moves": {"reference": pref, "sway": psway}, "approaches": approaches,
            "peaks": peaks,
            "sensors": {"joint_names": JOINTS,
                        "bias_nm": [10.0 * ((i % 7) - 3) for i in range(36)],
                        "bias_sigma_nm": [0.5 + 0.01 * i for i in range(36)],
                        "flagged": flagged},
            "series": series,
            "estimate": {"n_samples": 3000, "valid_fraction": 0.998, "springs_source":
                         "calibrated", "payload_kg": 0.0, "warnings": [warning]},
            "prediction": {"status": "ok", "error": None}}


BASIS = "every logged move's peak (the rule of the test)"


def verdict_of(level: str, reason: str, measured: tuple[float, int, str] | None,
               estimated: tuple[float, int, str] | None) -> dict[str, Any]:
    """A walk's verdict as results.json holds it; peaks (peak, step, joint) of swing moves."""
    def peak(p: tuple[float, int, str] | None) -> dict[str, Any] | None:
        return None if p is None else {"peak": p[0], "step": p[1], "joint": p[2],
                                       "kind": "swing", "move": 4 * (p[1] - 1) + 1}
    return {"level": level, "reason": reason, "basis": BASIS, "measured": peak(measured),
            "estimated": peak(estimated)}


REFERENCE_VERDICT = verdict_of("FAIL", "measured peak 104.6 % > 100.0 % (fail)",
                               (1.046, 5, "leg3_knee_pitch"), (1.031, 5, "leg3_knee_pitch"))
"""Step 5's swing: the steps' largest (frac 1.0), measured 104.6 %, estimated 103.1 %."""
SWAY_VERDICT = verdict_of("PASS", "measured peak 80.1 % <= 90.0 % (warn)",
                          (0.801, 5, "leg3_knee_pitch"), (0.795, 5, "leg3_knee_pitch"))


def make_doc() -> dict[str, Any]:
    """A complete results document with two walks and a calibration."""
    k = [38000.0, 39500.0, 41000.0, 36500.0, 40200.0, 37700.0]
    return copy.deepcopy({
        "schema": "swaylab-results", "schema_version": 3, "swaylab_version": "0.1.0",
        "robot": {"name": "athlete", "robot_file": "athlete.toml", "urdf": "athlete.urdf",
                  "urdf_sha256": "0" * 64, "n_legs": 6, "joints_per_leg": 6,
                  "leg_names": [f"leg{i}" for i in range(1, 7)], "mass_kg": 895.0,
                  "default": True},
        "verdict": {"level": "FAIL", "walks": {"reference": "FAIL", "sway": "PASS"},
                    "reason": "reference: measured peak 104.6 % > 100.0 % (fail)",
                    "basis": BASIS},
        "complete": True, "failures": [],
        "run": {"robot": {"name": "athlete", "n_legs": 6, "n_joints": 36, "mass_kg": 895.0},
                "payload_kg": 0.0,
                "logs": [{"role": "calibration", "name": "calibration.mcap", "format": "mcap",
                          "duration_s": 98.0, "n_samples": 4900,
                          "rates_hz": {"/joint_states": 50.0}, "warnings": []},
                         {"role": "reference", "name": "walk_reference.mcap", "format": "mcap",
                          "duration_s": 61.2, "n_samples": 3060,
                          "rates_hz": {"/joint_states": 50.0, f"/imu{EVIL}": 100.0},
                          "warnings": [f"topic /imu: frame_id {EVIL} unknown"]},
                         {"role": "sway", "name": "walk_sway.mcap", "format": "mcap",
                          "duration_s": 63.6, "n_samples": 3180,
                          "rates_hz": {"/joint_states": 50.0}, "warnings": []}],
                "springs_input": {"kind": "calibration", "name": "calibration.mcap"},
                "rig": None,
                "stages": [{"stage": "ingest", "item": "calibration.mcap", "status": "ok",
                            "wall_s": 1.25, "summary": "4900 samples"},
                           {"stage": "calibrate", "item": "calibration.mcap", "status": "ok",
                            "wall_s": 2.5, "summary": "laser mode"}],
                "thresholds": {"fail_ratio": 1.0, "warn_ratio": 0.9}},
        "springs": {"model": "linear", "mode": "laser", "source": "calibrated from "
                    "calibration.mcap", "k_zz": k, "k_zz_sigma": [310.0, 295.0, 330.0, 301.0,
                                                                  288.0, 322.0],
                    "k_xx": k, "k_yy": k},
        "calibration": {"log": "calibration.mcap", "mode": "laser", "model": "linear",
                        "converged": True, "identifiable": True, "rank": 6,
                        "condition_number": 12.5,
                        "parameter_names": [f"k_zz_leg{i}" for i in range(1, 7)],
                        "sigma": [310.0, 295.0, 330.0, 301.0, 288.0, 322.0],
                        "correlation": [[1.0 if i == j else 0.1 for j in range(6)]
                                        for i in range(6)],
                        "unidentified": [], "n_holds": 3,
                        "residuals": [{"hold": h, "sensor": f"corner_{c}",
                                       "measured": 0.9 + 0.01 * c, "predicted": 0.9,
                                       "sigma": 0.001, "normalised": 0.4 * c - 1.2 + h}
                                      for h in range(3) for c in range(1, 7)],
                        "loho_error": 0.0021, "warnings": []},
        "reference": {**_walk("walk_reference.mcap", REFERENCE_STEPS, [], f"dropped {EVIL}"),
                      "verdict": REFERENCE_VERDICT},
        "sway": {**_walk("walk_sway.mcap", SWAY_STEPS, ["leg3_knee_roll", EVIL], "no issue"),
                 "verdict": SWAY_VERDICT},
    })
