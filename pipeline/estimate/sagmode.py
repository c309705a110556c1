"""Which walking mode a log shows: brakes (the chassis sags as a foot lifts and stays sagged)
or the sag-compensating gait (thesis §7.3-7.4: the planted legs bring the chassis back to its
height and attitude; the position-controlled legs level it once the foot has unloaded, so it
dips during the lift, :mod:`pipeline.gait.sagcomp`).

In: an :class:`~pipeline.estimate.container.Estimate` (its sagged body pose (N, 7) {W}, its
moves and walks). Out: per lift move how far the lift leaves the chassis from where it
started, in height (m) and tilt (rad), and the dip during the lift (m)
(:func:`lift_holds`), and per walk the mode (:func:`walk_modes`): ``sag_compensating`` when
every lift returns the chassis within ``HOLD_Z_M`` and ``HOLD_TILT_RAD``, ``brakes`` when one
does not, ``unknown`` without a lift.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.estimate.container import Estimate

HOLD_Z_M = 1e-3
"""Height change within which a lift returns the chassis (issue 20: 1 mm)."""
HOLD_TILT_RAD = 1e-3
"""Tilt within which a lift returns the chassis (issue 20: 1 mrad)."""


def lift_holds(est: Estimate) -> list[dict[str, Any]]:
    """Per lift move of ``est``: ``index``, ``leg``, ``step``, ``t_start``, ``dz_m`` (|change
    of the chassis height from the move's first to its last valid sample|, m), ``tilt_rad``
    (angle between the chassis z axis there) and ``dip_m`` (range of the height over the
    move)."""
    out = []
    up = Rotation.from_quat(est.base_pose[:, 3:]).apply([0.0, 0.0, 1.0])
    for m in est.moves:
        if m.kind != "lift":
            continue
        rows = np.flatnonzero((est.t >= m.t_start) & (est.t <= m.t_end) & est.valid)
        if rows.size < 2:
            continue
        z = est.base_pose[rows, 2]
        tilt = np.arccos(np.clip(up[rows[-1]] @ up[rows[0]], -1.0, 1.0))
        out.append({"index": m.index, "leg": m.leg, "step": m.step, "t_start": m.t_start,
                    "dz_m": float(abs(z[-1] - z[0])), "tilt_rad": float(tilt),
                    "dip_m": float(z.max() - z.min())})
    return out


def walk_modes(est: Estimate) -> list[dict[str, Any]]:
    """Per walk (``est.segments``, or the whole log): ``walk`` (0-based), ``mode``,
    ``lifts`` (count), ``max_dz_m``, ``max_tilt_rad``, ``max_dip_m`` (the largest of
    :func:`lift_holds`' values; module docstring)."""
    holds = lift_holds(est)
    spans = ([(s.t_start, s.t_end) for s in est.segments] if est.segments
             else [(float(est.t[0]), float(est.t[-1]))] if len(est.t) else [])
    out = []
    for k, (a, b) in enumerate(spans):
        mine = [h for h in holds if a <= h["t_start"] <= b]
        dz = max((h["dz_m"] for h in mine), default=float("nan"))
        tilt = max((h["tilt_rad"] for h in mine), default=float("nan"))
        dip = max((h["dip_m"] for h in mine), default=float("nan"))
        mode = ("unknown" if not mine else "sag_compensating"
                if dz <= HOLD_Z_M and tilt <= HOLD_TILT_RAD else "brakes")
        out.append({"walk": k, "mode": mode, "lifts": len(mine), "max_dz_m": dz,
                    "max_tilt_rad": tilt, "max_dip_m": dip})
    return out
