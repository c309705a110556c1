"""The costs of every move of a plan at once (thesis §4.5, §6.4, ch. 5, §3.3).

In: a robot, a :class:`~pipeline.gait.skeleton.GaitPlan` of M moves, its geometry (a
:class:`~pipeline.statics.pose.PoseStatics` of M poses, :func:`pipeline.gait.evaluate.
plan_geometry`), the force model, mu_s and the tolerance springs. Out: the
:class:`~pipeline.gait.evaluate.PlanCost` :func:`pipeline.gait.evaluate.cost_moves_per_move`
computes move by move, the same numbers (tested), from arrays over the moves:

* forces F (M, L, 3) N in {W}: the geometry's (NaN -> 0 where it has none), or the LP's
  (one LP a move, the only per-move loop: :func:`pipeline.gait.evaluate.move_lp`);
* joint torques tau = tau_g - J^T F (M, L, n) N m, ratios |tau| / tau_max, the largest over
  the loaded legs' joints and its joint (the first of equal ones);
* friction needed max |f_t| / f_z over the pressed loaded feet (eq. 6.7);
* chapter-5 tolerances of the loaded feet of every feasible move in one call of
  :func:`pipeline.gait.sensitivity.tolerances` (its maths is per foot), split back per move;
* SSM, conservative SSM and NESM (:func:`pipeline.gait.margins.support_margins`).
"""

from __future__ import annotations

import time

import numpy as np

from pipeline.gait.evaluate import (
    SPRINGS_FAILED,
    MoveCost,
    PlanCost,
    move_lp,
    tolerance_springs,
)
from pipeline.gait.lp import LPWorkspace
from pipeline.gait.margins import support_margins
from pipeline.gait.sensitivity import Tolerances, tolerances
from pipeline.gait.skeleton import GaitPlan
from pipeline.robot.model import Robot
from pipeline.robot.poses import hip_azimuths_rad
from pipeline.statics.pose import PoseStatics
from pipeline.statics.springs import Springs


def _split_tolerances(tol: Tolerances, counts: np.ndarray) -> list[Tolerances]:
    """One :class:`Tolerances` per move from the feet of all of them (``counts`` per move)."""
    cuts = np.cumsum(counts)[:-1]
    fields = {k: np.split(getattr(tol, k), cuts) for k in tol.__dataclass_fields__}
    return [Tolerances(**{k: v[m] for k, v in fields.items()}) for m in range(len(counts))]


def cost_moves_batched(robot: Robot, plan: GaitPlan, st: PoseStatics, model: str, *,
                       mu_s: float, springs: Springs | None, with_tolerances: bool
                       ) -> PlanCost:
    """:func:`pipeline.gait.evaluate.cost_moves` over every move at once (module docstring)."""
    n_legs, n = robot.n_legs, robot.joints_per_leg
    tau_max = robot.tau_max_nm.reshape(n_legs, n)
    n_moves = len(plan.moves)
    loaded = np.array([m.goal.lift_m <= 0 for m in plan.moves]).reshape(n_moves, n_legs)
    infeasible = ~np.asarray(st.ok, bool)
    reasons = ["" if ok else SPRINGS_FAILED for ok in st.ok]
    forces = np.nan_to_num(st.forces_world_n)
    jac, tg = st.jacobian, st.gravity_torque_nm
    tau = tg - np.einsum("mlkj,mlk->mlj", jac, forces)
    lp_times: list[float] = []
    if model.startswith("lp"):
        workspace = LPWorkspace()
        solved = []
        for m in np.flatnonzero(~infeasible).tolist():  # one LP a move (lp.py)
            t0 = time.perf_counter()
            got, why = move_lp(robot, st, m, loaded[m], forces[m], model, mu_s, workspace)
            lp_times.append(time.perf_counter() - t0)
            if got is None:
                infeasible[m], reasons[m] = True, why
            else:
                forces[m] = got
                solved.append(m)
        # the LP's forces in a fresh array, as the per-move path has them (einsum's summation
        # order follows the memory layout: the same layout gives the same last bits)
        lp_rows = np.array(solved, dtype=int)
        tau[lp_rows] = tg[lp_rows] - np.einsum("mlkj,mlk->mlj", jac[lp_rows],
                                               np.ascontiguousarray(forces[lp_rows]))
    ratio = np.abs(tau) / tau_max
    masked = np.where(loaded[:, :, None], ratio, -np.inf).reshape(n_moves, -1)
    crit = np.argmax(masked, axis=1) if n_moves else np.zeros(0, int)
    top = masked[np.arange(n_moves), crit]
    with np.errstate(divide="ignore", invalid="ignore"):
        mu = np.hypot(forces[..., 0], forces[..., 1]) / forces[..., 2]
    pressed = loaded & (forces[..., 2] > 1e-6)  # none on an infeasible pose (no forces)
    mu_max = np.where(pressed, mu, -np.inf).max(axis=1, initial=-np.inf)
    mu_max = np.where(pressed.any(axis=1), mu_max,
                      np.where(loaded.any(axis=1), np.nan, 0.0))
    tols: list[Tolerances | None] = [None] * n_moves
    if with_tolerances and (~infeasible).any():
        k_springs = springs or tolerance_springs(robot)
        az = hip_azimuths_rad(robot)
        rows = loaded & ~infeasible[:, None]
        legs = np.nonzero(rows)[1]
        feet = tolerances(tau[rows], forces[rows], jac[rows], tau_max[legs], az[legs],
                          k_springs.k_zz_n_per_m[legs], k_springs.k_xx_n_per_m[legs])
        keep = np.flatnonzero(~infeasible)
        for k, t in zip(keep, _split_tolerances(feet, rows[keep].sum(axis=1)), strict=True):
            tols[k] = t
    marg = support_margins(st.contact_world_m, loaded, st.com_world_m)
    out = []
    for i, mv in enumerate(plan.moves):  # the containers (no arithmetic)
        bad = bool(infeasible[i])
        out.append(MoveCost(
            index=mv.index, step=mv.step, kind=mv.kind, leg=mv.leg, label=mv.label,
            base_pose=st.base_pose_used[i], loaded=loaded[i], forces_world_n=forces[i],
            tau_ratio=ratio[i].ravel(), max_ratio=float("nan") if bad else float(top[i]),
            critical_joint=robot.joint_names[int(crit[i])], ssm_m=float(marg.ssm_m[i]),
            ssm_conservative_m=float(marg.ssm_conservative_m[i]),
            nesm_m=float(marg.nesm_m[i]), mu_needed=float("nan") if bad else float(mu_max[i]),
            tolerances=tols[i], infeasible=bad, reason=reasons[i]))
    return PlanCost(moves=tuple(out), lp_times_s=tuple(lp_times))
