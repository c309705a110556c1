"""Per-move slope results of a prediction (thesis §3.3.2, §7.5.4): margins, friction, extension.

In: the robot, the :class:`~pipeline.gait.slope.SlopePlan` of the reference gait and the
approaches' results (:class:`~pipeline.gait.predict.ApproachResult`). Out: the approaches with
every move a leg cannot reach marked infeasible (its costs were computed at angles that do not
reach the target), and a JSON-ready dict (the ``slope`` block of ``prediction.json``,
:mod:`pipeline.gait.output`):

* ``angle_deg``, ``heading_deg`` (uphill, {W} from +x), ``chassis``, ``body_drop_m`` (level
  chassis lowered by, :func:`~pipeline.gait.slope.level_body_drop_m`), ``normal`` (3,);
* ``nesm_start_m``, ``nesm_optimum_shift_m`` [x, y] m in {W}, ``nesm_at_optimum_m``, the
  largest NESM found ``nesm_max_m`` and ``nesm_tie_uphill_m`` [lo, hi] (m along the uphill
  direction: the shifts through the optimum within 1 mm of that largest NESM)
  (:func:`~pipeline.gait.nesmopt.nesm_optimum_shift`);
* ``approaches.<name>``: ``full_extension`` (per leg that reaches it: ``leg`` and the
  ``moves`` [{index, label, step, reach_margin_m}] where its reach margin is below
  :data:`~pipeline.gait.slope.FULL_EXTENSION_M`), and per move ``index``, ``label``,
  ``nesm_m``, ``reach_margin_m`` (L) m, ``joint_limit_margin_rad`` (L), ``unreachable_legs``,
  ``mu_needed_slope`` (|f_t| / f_n in the slope's frame over the loaded feet).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from pipeline.gait.nesmopt import nesm_optimum_shift
from pipeline.gait.slope import (
    FULL_EXTENSION_M,
    SlopePlan,
    ik_with_reach,
    leg_margins,
    slope_mu_needed,
)
from pipeline.robot.model import Robot


def _approach(robot: Robot, sp: SlopePlan, a: Any, ref_kind: bool) -> tuple[Any, dict[str, Any]]:
    goals = [m.goal for m in a.plan.moves]
    base = np.array([w.base_pose for w in goals])
    q = np.array([w.q_rad for w in goals])
    contacts = np.array([w.contacts_world_m for w in goals])
    if ref_kind:
        bad = sp.unreachable[1:]
    else:
        _, bad = ik_with_reach(robot, base, contacts, a.plan.moves[0].start.q_rad)
    reach, limit = leg_margins(robot, base, q, contacts)
    costs = a.cost.moves
    forces = np.array([m.forces_world_n for m in costs])
    loaded = np.array([m.loaded for m in costs])
    mu = slope_mu_needed(forces, loaded, sp.slope)
    moves, marked = [], []
    for i, m in enumerate(costs):
        legs = (np.flatnonzero(bad[i]) + 1).tolist()
        if legs and not m.infeasible:
            m = dataclasses.replace(m, infeasible=True, max_ratio=float("nan"),
                                    mu_needed=float("nan"),
                                    reason=f"leg(s) {legs} cannot reach their targets on the "
                                    "slope (full extension or a joint limit)")
        marked.append(m)
        moves.append({"index": m.index, "label": m.label, "step": m.step, "nesm_m": m.nesm_m,
                      "reach_margin_m": reach[i], "joint_limit_margin_rad": limit[i],
                      "unreachable_legs": legs,
                      "mu_needed_slope": float("nan") if m.infeasible else float(mu[i])})
    full = []
    for li in range(robot.n_legs):
        at = [{"index": c.index, "label": c.label, "step": c.step,
               "reach_margin_m": float(reach[i, li])}
              for i, c in enumerate(costs) if reach[i, li] < FULL_EXTENSION_M]
        if at:
            full.append({"leg": li + 1, "moves": at})
    cost = dataclasses.replace(a.cost, moves=tuple(marked))
    return dataclasses.replace(a, cost=cost), {"full_extension": full, "moves": moves}


def slope_report(robot: Robot, sp: SlopePlan, approaches: dict[str, Any]
                 ) -> tuple[dict[str, Any], dict[str, Any]]:
    """(approaches with unreachable moves marked infeasible, the ``slope`` dict) (module
    docstring)."""
    opt = nesm_optimum_shift(robot, sp.slope, sp.plan.moves[0].start)
    out_apps, blocks = {}, {}
    for name, a in approaches.items():
        out_apps[name], blocks[name] = _approach(robot, sp, a, a.plan is sp.plan)
    doc = {"angle_deg": math.degrees(sp.slope.angle_rad),
           "heading_deg": math.degrees(sp.slope.heading_rad), "chassis": sp.slope.chassis,
           "body_drop_m": sp.body_drop_m, "normal": sp.slope.normal,
           "nesm_start_m": opt.nesm_start_m, "nesm_optimum_shift_m": opt.shift_xy_m,
           "nesm_at_optimum_m": opt.nesm_optimum_m, "nesm_max_m": opt.nesm_max_m,
           "nesm_tie_uphill_m": list(opt.tie_uphill_m), "approaches": blocks}
    return out_apps, doc

