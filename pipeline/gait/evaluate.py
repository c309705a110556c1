"""Predicted cost of every move of a plan under one force model (thesis §4.5, §6.4, ch. 5).

In: a robot, a :class:`~pipeline.gait.skeleton.GaitPlan`, the force model, mu_s and the tire
springs. Out: one :class:`MoveCost` per move, evaluated at the move's goal waypoint (for a
lift: the stepping leg at its lift waypoint; a swing: at its drop waypoint; plant and shift:
all feet down), the thesis' data points.

Force models and the one geometry every model of a plan is costed on
(:func:`plan_geometry`, built by :func:`pipeline.statics.pose.pose_statics`):

==================  ===========================================  ==============================
model               forces                                       geometry
==================  ===========================================  ==============================
zero_interaction    pseudo-inverse, §2.2.1 / §4.3                commanded pose (rigid robot)
springs             spring-mass solution, §2.2.2                 pose after sag
lp_tangential       LP, f_z pinned (§6.4.1) to the springs' f_z  with springs: pose after sag;
                    (or the zero-interaction f_z without)        without: commanded pose
lp_full             LP, all components (§6.4.2)                  as lp_tangential
==================  ===========================================  ==============================

After sag the balance uses the spring model's displaced contact points and centre of mass, so
normal forces pinned from the spring solution balance the weight exactly there and the
tangential LP is feasible (pinning them on the unsagged contacts left a moment imbalance that
no tangential force on flat ground can remove: every move was infeasible). The springs (default
4 kgf/mm; another robot's ``[defaults] k_zz``) also set the chapter-5 tolerances
(bump = df_z / k_z, footfall offset = df_t / k_x).

A pose whose forces cannot be found (an LP that is infeasible, a spring solution that tips)
gets ``infeasible=True``, a reason and NaN costs: never a silent number.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.errors import StaticsError
from pipeline.gait.lp import LPWorkspace, balanced_normal_forces, force_lp
from pipeline.gait.sensitivity import Tolerances, tolerances
from pipeline.gait.skeleton import GaitPlan
from pipeline.gait.stability import conservative_stability_margin, nesm, static_stability_margin
from pipeline.robot.model import Robot
from pipeline.robot.poses import hip_azimuths_rad
from pipeline.statics.pose import PoseStatics, pose_statics
from pipeline.statics.springs import Springs

FORCE_MODELS = ("zero_interaction", "springs", "lp_tangential", "lp_full")
SPRINGS_FAILED = "the spring-mass solution tips or loads a foot the plan lifts"
"""The reason of a move whose geometry has no force solution (``ok`` False)."""


@dataclass(frozen=True)
class MoveCost:
    """Cost of one move (see module docstring). forces_world_n (L, 3) N, zero on unloaded
    feet; tau_ratio (J,); max_ratio over the loaded legs' joints; critical_joint its name;
    ssm_m / ssm_conservative_m / nesm_m stability margins (m); mu_needed max |f_t|/f_z over the
    loaded feet; tolerances of the loaded feet (None if not computed) and their minima."""

    index: int
    step: int
    kind: str
    leg: int | None
    label: str
    base_pose: np.ndarray
    loaded: np.ndarray
    forces_world_n: np.ndarray
    tau_ratio: np.ndarray
    max_ratio: float
    critical_joint: str
    ssm_m: float
    ssm_conservative_m: float
    nesm_m: float
    mu_needed: float
    tolerances: Tolerances | None = None
    infeasible: bool = False
    reason: str = ""
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class PlanCost:
    """All moves of a plan; ``lp_times_s`` holds the wall time of each LP solve."""

    moves: tuple[MoveCost, ...]
    lp_times_s: tuple[float, ...] = ()

    @property
    def peak(self) -> float:
        """Largest max_ratio over the moves (NaN if every move is infeasible)."""
        vals = [m.max_ratio for m in self.moves if not m.infeasible]
        return float(max(vals)) if vals else float("nan")

    @property
    def peak_move(self) -> MoveCost | None:
        """The move of the peak."""
        ok = [m for m in self.moves if not m.infeasible]
        return max(ok, key=lambda m: m.max_ratio) if ok else None


def plan_geometry(robot: Robot, plan: GaitPlan, springs: Springs | None, *,
                  strict: bool = False) -> PoseStatics:
    """Forces and the geometry they balance at for the goal waypoint of every move (M moves).

    ``springs`` None: the commanded poses, zero-interaction forces of the planned contact set.
    Otherwise the spring-mass solution at the pose after sag (:func:`pose_statics`), flagged
    (``ok`` False) where it tips or loads a foot the plan says is lifted; where a move has
    no spring solution at all (fewer than three feet that can touch) every move is flagged
    (``strict``: the StaticsError is raised instead). Every approach of a plan is costed on
    this one geometry (module docstring)."""
    wps = [m.goal for m in plan.moves]
    base = np.array([w.base_pose for w in wps])
    q = np.array([w.q_rad for w in wps])
    loaded = np.array([w.lift_m <= 0 for w in wps])
    if springs is None:
        return pose_statics(robot, base, q, loaded=loaded)
    try:
        return pose_statics(robot, base, q, springs=springs,
                            lift_m=np.where(loaded, 0.0, np.inf), loaded=loaded,
                            on_failure="flag")
    except StaticsError:
        if strict:
            raise
        st = pose_statics(robot, base, q, loaded=loaded)
        return dataclasses.replace(st, ok=np.zeros(len(wps), bool),
                                   forces_world_n=np.full_like(st.forces_world_n, np.nan))


def evaluate_plan(robot: Robot, plan: GaitPlan, model: str = "zero_interaction", *,
                  mu_s: float = 1.0, springs: Springs | None = None,
                  with_tolerances: bool = True, batched: bool = True) -> PlanCost:
    """Cost of every move of ``plan`` (module docstring); ``batched`` see :func:`cost_moves`."""
    if model not in FORCE_MODELS:
        raise ValueError(f"force model must be one of {FORCE_MODELS}, got {model!r}")
    if model == "springs" and springs is None:
        springs = Springs.uniform(robot.n_legs)
    st = plan_geometry(robot, plan, None if model == "zero_interaction" else springs)
    return cost_moves(robot, plan, st, model, mu_s=mu_s, springs=springs,
                      with_tolerances=with_tolerances, batched=batched)


def tolerance_springs(robot: Robot) -> Springs:
    """The springs of the chapter-5 tolerances when none are given: the robot file's
    ``[defaults] k_zz`` (isotropic) for any robot but ATHLETE, else 4 kgf/mm."""
    k = robot.default_k_zz_n_m
    if robot.is_default or k is None:
        return Springs.uniform(robot.n_legs)
    return Springs.uniform(robot.n_legs, float(k))


def cost_moves(robot: Robot, plan: GaitPlan, st: PoseStatics, model: str, *, mu_s: float,
               springs: Springs | None, with_tolerances: bool, batched: bool = True
               ) -> PlanCost:
    """Costs of the moves of ``plan`` on the geometry ``st`` of :func:`plan_geometry`: the
    forces of ``st`` (``"zero_interaction"``, ``"springs"``) or the LP's on its geometry.

    ``batched`` (default): the torques, friction, tolerances and stability margins of every
    move at once (:mod:`pipeline.gait.evaluatebatch`; only the LPs are solved one move at a
    time); False: one move at a time (:func:`cost_moves_per_move`, the reference the batched
    path is tested against: the same numbers)."""
    if batched:
        from pipeline.gait.evaluatebatch import cost_moves_batched

        return cost_moves_batched(robot, plan, st, model, mu_s=mu_s, springs=springs,
                                  with_tolerances=with_tolerances)
    return cost_moves_per_move(robot, plan, st, model, mu_s=mu_s, springs=springs,
                               with_tolerances=with_tolerances)


def move_lp(robot: Robot, st: PoseStatics, i: int, loaded: np.ndarray, forces: np.ndarray,
            model: str, mu_s: float, workspace: LPWorkspace) -> tuple[np.ndarray | None, str]:
    """The LP forces (L, 3) N of move ``i`` of ``st`` (zero on the unloaded feet; the
    tangential LP's f_z balanced from ``forces``, §6.4.1), or None and the LP's reason."""
    n_legs, n = robot.n_legs, robot.joints_per_leg
    tau_max = robot.tau_max_nm.reshape(n_legs, n)
    ld = loaded
    c, com = st.contact_world_m[i], st.com_world_m[i]
    variant = "full" if model == "lp_full" else "tangential"
    fz = (balanced_normal_forces(c[ld], com, robot.weight_n, forces[ld])
          if variant == "tangential" else None)
    sol = force_lp(st.gravity_torque_nm[i][ld], st.jacobian[i][ld], tau_max[ld], c[ld], com,
                   robot.weight_n, mu_s, variant, fz, workspace=workspace)
    if sol.status != "optimal":
        return None, f"{model}: {sol.reason}"
    out = np.zeros((n_legs, 3))
    out[ld] = sol.forces
    return out, ""


def cost_moves_per_move(robot: Robot, plan: GaitPlan, st: PoseStatics, model: str, *,
                        mu_s: float, springs: Springs | None, with_tolerances: bool
                        ) -> PlanCost:
    """:func:`cost_moves` one move at a time (the reference of the batched path)."""
    n_legs, n = robot.n_legs, robot.joints_per_leg
    tau_max = robot.tau_max_nm.reshape(n_legs, n)
    k_springs = springs or tolerance_springs(robot)
    az = hip_azimuths_rad(robot)
    out, lp_times = [], []
    workspace = LPWorkspace()
    planned = np.array([m.goal.lift_m <= 0 for m in plan.moves])
    for i, mv in enumerate(plan.moves):
        ld = planned[i]
        ok = bool(st.ok[i])
        forces = np.nan_to_num(st.forces_world_n[i])
        reason = "" if ok else SPRINGS_FAILED
        infeasible = not ok
        jac, tg = st.jacobian[i], st.gravity_torque_nm[i]
        c, com = st.contact_world_m[i], st.com_world_m[i]
        if model.startswith("lp") and not infeasible:
            t0 = time.perf_counter()
            lp_forces, why = move_lp(robot, st, i, ld, forces, model, mu_s, workspace)
            lp_times.append(time.perf_counter() - t0)
            if lp_forces is not None:
                forces = lp_forces
            else:
                infeasible, reason = True, why
        tau = tg - np.einsum("lkj,lk->lj", jac, forces)
        ratio = np.abs(tau) / tau_max
        masked = np.where(ld[:, None], ratio, -np.inf)
        j = int(np.argmax(masked))
        with np.errstate(divide="ignore", invalid="ignore"):
            mu = np.hypot(forces[ld, 0], forces[ld, 1]) / forces[ld, 2]
        pressed = forces[ld, 2] > 1e-6  # none on an infeasible pose (no forces)
        mu_max = (float(np.max(mu[pressed])) if pressed.any()
                  else float("nan") if ld.any() else 0.0)
        tol = None
        if with_tolerances and not infeasible:
            tol = tolerances(tau[ld], forces[ld], jac[ld], tau_max[ld], az[ld],
                             k_springs.k_zz_n_per_m[ld], k_springs.k_xx_n_per_m[ld])
        out.append(MoveCost(
            index=mv.index, step=mv.step, kind=mv.kind, leg=mv.leg, label=mv.label,
            base_pose=st.base_pose_used[i], loaded=ld, forces_world_n=forces,
            tau_ratio=ratio.ravel(),
            max_ratio=float("nan") if infeasible else float(masked.ravel()[j]),
            critical_joint=robot.joint_names[j], ssm_m=static_stability_margin(c, ld, com),
            ssm_conservative_m=conservative_stability_margin(c, ld, com),
            nesm_m=nesm(c, ld, com), mu_needed=float("nan") if infeasible else mu_max,
            tolerances=tol, infeasible=infeasible, reason=reason))
    return PlanCost(moves=tuple(out), lp_times_s=tuple(lp_times))
