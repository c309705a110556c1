"""Predicted cost of every move of a plan under one force model (thesis §4.5, §6.4, ch. 5).

In: a robot, a :class:`~pipeline.gait.skeleton.GaitPlan`, the force model (``"zero_interaction"``
pseudo-inverse forces, §2.2.1/§4.3; ``"springs"`` the spring-mass solution, §2.2.2;
``"lp_tangential"`` / ``"lp_full"`` the null-space LP of :mod:`pipeline.gait.lp`, with the
tangential LP's normal forces from the zero-interaction solution, or from the springs if given),
mu_s and the tire springs (for the chapter-5 tolerances). Out: one :class:`MoveCost` per move,
evaluated at the move's goal waypoint (for a lift: the stepping leg at its lift waypoint; a
swing: at its drop waypoint; plant and shift: all feet down), the thesis' data points.

A pose whose forces cannot be found (an LP that is infeasible, a spring solution that tips)
gets ``infeasible=True``, a reason and NaN costs: never a silent number.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.errors import StaticsError
from pipeline.gait.lp import LPWorkspace, force_lp
from pipeline.gait.sensitivity import Tolerances, tolerances
from pipeline.gait.skeleton import GaitPlan
from pipeline.gait.stability import conservative_stability_margin, nesm, static_stability_margin
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.robot.poses import hip_azimuths_rad
from pipeline.statics.compliant import solve_compliant
from pipeline.statics.pseudoinverse import zero_interaction_forces
from pipeline.statics.springs import Springs

FORCE_MODELS = ("zero_interaction", "springs", "lp_tangential", "lp_full")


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


def _normal_forces(robot: Robot, contact: np.ndarray, com: np.ndarray, loaded: np.ndarray,
                   springs: Springs | None) -> tuple[np.ndarray, np.ndarray]:
    """(forces (M, L, 3), ok (M,)) from the springs if given, else zero-interaction."""
    if springs is None:
        return zero_interaction_forces(contact, com, robot.weight_n, loaded), np.ones(
            len(contact), bool)
    lift = np.where(loaded, 0.0, np.inf)
    sol = solve_compliant(contact, com, robot.weight_n, springs, lift, on_failure="flag")
    ok = sol.converged & np.all(sol.in_contact == loaded, axis=1)
    return np.nan_to_num(sol.forces_world_n), ok


def evaluate_plan(robot: Robot, plan: GaitPlan, model: str = "zero_interaction", *,
                  mu_s: float = 1.0, springs: Springs | None = None,
                  with_tolerances: bool = True) -> PlanCost:
    """Cost of every move of ``plan`` (module docstring)."""
    if model not in FORCE_MODELS:
        raise ValueError(f"force model must be one of {FORCE_MODELS}, got {model!r}")
    wps = [m.goal for m in plan.moves]
    base = np.array([w.base_pose for w in wps])
    q = np.array([w.q_rad for w in wps])
    loaded = np.array([w.lift_m <= 0 for w in wps])
    kin = leg_kinematics(robot, base, q)
    assert kin.jacobian is not None and kin.gravity_torque_nm is not None
    n_legs, n = robot.n_legs, robot.joints_per_leg
    tau_max = robot.tau_max_nm.reshape(n_legs, n)
    use_springs = (springs or Springs.uniform(n_legs)) if model == "springs" else (
        springs if model == "lp_tangential" else None)
    try:
        f0, ok = _normal_forces(robot, kin.contact_world_m, kin.com_world_m, loaded, use_springs)
    except StaticsError as err:
        f0, ok = np.zeros_like(kin.contact_world_m), np.zeros(len(wps), bool)
        why0 = str(err)
    else:
        why0 = "the spring-mass solution tips or unloads a foot"
    k_springs = springs or Springs.uniform(n_legs)
    az = hip_azimuths_rad(robot)
    out, lp_times = [], []
    workspace = LPWorkspace()
    for i, mv in enumerate(plan.moves):
        ld = loaded[i]
        forces = f0[i].copy()
        reason = "" if ok[i] else why0
        infeasible = not ok[i]
        if model.startswith("lp") and not infeasible:
            variant = "full" if model == "lp_full" else "tangential"
            t0 = time.perf_counter()
            sol = force_lp(kin.gravity_torque_nm[i][ld], kin.jacobian[i][ld], tau_max[ld],
                           kin.contact_world_m[i][ld], kin.com_world_m[i], robot.weight_n,
                           mu_s, variant, f0[i][ld, 2] if variant == "tangential" else None,
                           workspace=workspace)
            lp_times.append(time.perf_counter() - t0)
            if sol.status == "optimal":
                forces = np.zeros((n_legs, 3))
                forces[ld] = sol.forces
            else:
                infeasible, reason = True, f"{model}: {sol.reason}"
        tau = kin.gravity_torque_nm[i] - np.einsum("lkj,lk->lj", kin.jacobian[i], forces)
        ratio = np.abs(tau) / tau_max
        masked = np.where(ld[:, None], ratio, -np.inf)
        j = int(np.argmax(masked))
        with np.errstate(divide="ignore", invalid="ignore"):
            mu = np.hypot(forces[ld, 0], forces[ld, 1]) / forces[ld, 2]
        mu_max = float(np.nanmax(np.where(forces[ld, 2] > 1e-6, mu, np.nan))) if ld.any() else 0.0
        tol = None
        if with_tolerances and not infeasible:
            tol = tolerances(tau[ld], forces[ld], kin.jacobian[i][ld], tau_max[ld], az[ld],
                             k_springs.k_zz_n_per_m[ld], k_springs.k_xx_n_per_m[ld])
        c, com = kin.contact_world_m[i], kin.com_world_m[i]
        out.append(MoveCost(
            index=mv.index, step=mv.step, kind=mv.kind, leg=mv.leg, label=mv.label,
            base_pose=base[i], loaded=ld, forces_world_n=forces, tau_ratio=ratio.ravel(),
            max_ratio=float("nan") if infeasible else float(masked.ravel()[j]),
            critical_joint=robot.joint_names[j], ssm_m=static_stability_margin(c, ld, com),
            ssm_conservative_m=conservative_stability_margin(c, ld, com),
            nesm_m=nesm(c, ld, com), mu_needed=float("nan") if infeasible else mu_max,
            tolerances=tol, infeasible=infeasible, reason=reason))
    return PlanCost(moves=tuple(out), lp_times_s=tuple(lp_times))
