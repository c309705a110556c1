"""What kind of run a log is, so that a batch does not present a calibration run as a walk.

In: whether the log holds the calibration Range topics (corner heights, tire compressions:
``Telemetry.corner_heights`` / ``tire_compressions``), the estimated body pose (N, 7) in {W}
(``x y z qx qy qz qw``, m) with its valid samples (N,) bool, and the wheel radius (m). Out:
``(kind, note)``: ``kind`` is one of :data:`KINDS`, ``note`` a sentence for the log's page
("" for a walk).

- ``calibration``: the log holds calibration Range readings (laser corner heights or tire
  compressions, thesis §7.5.2): its "steps" are the routine's single-leg lifts;
- ``stationary``: no range readings, but the body ends less than a wheel radius from where it
  started (no forward progress: lifts in place, a test stand, a standing log);
- ``walk``: anything else.
"""

from __future__ import annotations

import numpy as np

KINDS = ("walk", "calibration", "stationary")


def run_kind(has_calibration_ranges: bool, base_pose: np.ndarray, valid: np.ndarray,
             wheel_radius_m: float) -> tuple[str, str]:
    """``(kind, note)`` of a log (module docstring)."""
    if has_calibration_ranges:
        return ("calibration", "a calibration run (the log holds calibration range readings): "
                "its steps are the routine's lifts, not a walk; fit the tire springs from it "
                "with swaylab calibrate, or pass it to swaylab batch --calibration")
    rows = np.flatnonzero(np.asarray(valid, dtype=bool))
    if rows.size < 2:
        return "walk", ""
    travel_m = float(np.hypot(*(base_pose[rows[-1], :2] - base_pose[rows[0], :2])))
    if travel_m < wheel_radius_m:
        return ("stationary", f"no forward progress: the body ends {1000 * travel_m:.0f} mm "
                "from where it started (less than a wheel radius); its steps are lifts in "
                "place, not a walk")
    return "walk", ""
