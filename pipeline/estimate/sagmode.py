"""Which walking mode a log shows: brakes (the chassis sags as a foot lifts) or the
sag-compensating gait (thesis §7.3-7.4: the planted legs hold the chassis at its height and
attitude while a foot lifts).

In: an :class:`~pipeline.estimate.container.Estimate` (its sagged body pose (N, 7) {W}, its
moves and walks). Out: per lift move the chassis' height range (m) and its largest tilt from
the attitude at the lift's start (rad) (:func:`lift_holds`), and per walk the mode
(:func:`walk_modes`): ``sag_compensating`` when every lift holds the chassis within
``HOLD_Z_M`` and ``HOLD_TILT_RAD``, ``brakes`` when one does not, ``unknown`` without a lift.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.estimate.container import Estimate

HOLD_Z_M = 1e-3
"""Chassis height range within which a lift holds it (issue 20: 1 mm)."""
HOLD_TILT_RAD = 1e-3
"""Chassis tilt within which a lift holds it (issue 20: 1 mrad)."""


def lift_holds(est: Estimate) -> list[dict[str, Any]]:
    """Per lift move of ``est``: ``index``, ``leg``, ``step``, ``t_start``, ``dz_m`` (range of
    the chassis height over the move, m) and ``tilt_rad`` (largest angle of the chassis z axis
    from its direction at the move's start), over the valid samples."""
    out = []
    up = Rotation.from_quat(est.base_pose[:, 3:]).apply([0.0, 0.0, 1.0])
    for m in est.moves:
        if m.kind != "lift":
            continue
        rows = np.flatnonzero((est.t >= m.t_start) & (est.t <= m.t_end) & est.valid)
        if rows.size < 2:
            continue
        z = est.base_pose[rows, 2]
        tilt = np.arccos(np.clip(up[rows] @ up[rows[0]], -1.0, 1.0))
        out.append({"index": m.index, "leg": m.leg, "step": m.step, "t_start": m.t_start,
                    "dz_m": float(z.max() - z.min()), "tilt_rad": float(tilt.max())})
    return out


def walk_modes(est: Estimate) -> list[dict[str, Any]]:
    """Per walk (``est.segments``, or the whole log): ``walk`` (0-based), ``mode``,
    ``lifts`` (count), ``max_dz_m``, ``max_tilt_rad`` (module docstring)."""
    holds = lift_holds(est)
    spans = ([(s.t_start, s.t_end) for s in est.segments] if est.segments
             else [(float(est.t[0]), float(est.t[-1]))] if len(est.t) else [])
    out = []
    for k, (a, b) in enumerate(spans):
        mine = [h for h in holds if a <= h["t_start"] <= b]
        dz = max((h["dz_m"] for h in mine), default=float("nan"))
        tilt = max((h["tilt_rad"] for h in mine), default=float("nan"))
        mode = ("unknown" if not mine else "sag_compensating"
                if dz <= HOLD_Z_M and tilt <= HOLD_TILT_RAD else "brakes")
        out.append({"walk": k, "mode": mode, "lifts": len(mine), "max_dz_m": dz,
                    "max_tilt_rad": tilt})
    return out
