"""One step's body-offset problem: torque ratios, reachability and stability as functions of the
body offset, with exact first derivatives (thesis §4.3-4.4, eqs. 4.5-4.11).

In: the robot, the reference body pose of a step (7,), the footfalls before it (L, 3) m {W}, the
stepping leg (1-based), its target footfall (3,), the lift height (m), the optimised DOF subset
(names from ``DOF_NAMES``), the waypoint at which the stepping leg is held (``"lift"`` or
``"drop"``), the reachability waypoints of the stepping leg, and reference joint angles whose IK
branches are followed. Out: :meth:`StepProblem.evaluate` -> :class:`StepEval` at an offset
theta (D,) in the DOF subset's units (m, rad).

Body offset (eq. 4.9 with the world-fixed footfalls): p = p_ref + (dx, dy, dz),
R = Rz(dpsi) Ry(dtheta) Rx(dphi) R_ref. Footfalls never change; the stepping leg's tire is
``lift_height_m`` above its old (lift) or new (drop) footfall. Loaded legs: all but the stepping
leg. Everything is differentiated along the body twists of the DOFs: d q from the implicit IK
(:mod:`pipeline.robot.ik`, :mod:`pipeline.robot.ik_rates`), the frame rates
(:mod:`pipeline.robot.kinematics_rates`), the zero-interaction force rates
(:mod:`pipeline.gait.zistatics`) and
    d tau = d tau_grav - dJ^T f - J^T df     (tau = tau_grav - J^T f, eq. 2.19).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from pipeline.gait.errors import OptimisationError
from pipeline.gait.stability import convex_hull_ccw
from pipeline.gait.zistatics import zero_interaction_at
from pipeline.robot.ik import Branch, ankle_targets, branch_ik, find_branch, has_closed_form
from pipeline.robot.ik_branch import BranchIK
from pipeline.robot.ik_numeric import foot_targets
from pipeline.robot.ik_numeric_rates import NumericBranch, numeric_ik_rates, reach_measure_rates
from pipeline.robot.ik_rates import ik_rates, reach_rates
from pipeline.robot.kinematics_one import quat_matrix
from pipeline.robot.kinematics_rates import (
    FrameRates,
    LegFrames,
    contact_jacobian_rates,
    frame_rates,
    frames_at,
    gravity_torque_rates,
    robot_com_rate,
)
from pipeline.robot.model import Robot

DOF_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")
LIMIT_MARGIN_RAD = 1e-4
"""Joint limits are imposed this far inside Table 2.1's range, so an optimum on a limit still
passes :func:`pipeline.robot.ik.leg_ik`'s 1e-9 rad check."""
REACH_MARGIN = 0.02
"""Reachability: c2 <= 1 - REACH_MARGIN (keeps the knee off full stretch, where dq/dpose
blows up); legs without the closed form: the reach measure 1 - sigma_min/sigma_max of the foot
Jacobian <= 1 - REACH_MARGIN (:mod:`pipeline.robot.ik_numeric_rates`)."""


def check_dofs(dofs: tuple[str, ...] | list[str]) -> tuple[int, ...]:
    """Indices into ``DOF_NAMES``; raises OptimisationError for an empty or unknown subset."""
    names = tuple(dofs)
    if not names:
        raise OptimisationError("the DOF subset is empty; choose some of x y z roll pitch yaw")
    bad = [d for d in names if d not in DOF_NAMES]
    if bad:
        raise OptimisationError(f"unknown DOF {bad}; choose from {' '.join(DOF_NAMES)}")
    if len(set(names)) != len(names):
        raise OptimisationError(f"DOF subset {list(names)} repeats a name")
    return tuple(DOF_NAMES.index(d) for d in names)


def _quat_mul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, ...]:
    """Hamilton product a b of quaternions x y z w (the rotation a after b)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def offset_pose(ref_pose: np.ndarray, theta_full: np.ndarray) -> np.ndarray:
    """Body pose (7,) at the full offset (6,) = dx dy dz droll dpitch dyaw about ``ref_pose``:
    R = Rz(dyaw) Ry(dpitch) Rx(droll) R_ref as the quaternion product of the three elementary
    rotations and the reference (written out: the same product scipy's ``Rotation`` forms)."""
    half = 0.5 * np.asarray(theta_full[3:6], float)
    cr, cp, cy = np.cos(half)
    sr, sp, sy = np.sin(half)
    euler = _quat_mul(_quat_mul((0.0, 0.0, float(sy), float(cy)), (0.0, float(sp), 0.0, float(cp))),
                      (float(sr), 0.0, 0.0, float(cr)))
    ref_q = np.asarray(ref_pose[3:], float)
    ref_q = ref_q / np.sqrt(ref_q @ ref_q)
    quat = np.array(_quat_mul(euler, tuple(float(v) for v in ref_q)))
    out = np.empty(7)
    out[:3] = ref_pose[:3] + theta_full[:3]
    out[3:] = quat / np.sqrt(quat @ quat)
    return out


def twist_basis(theta_full: np.ndarray, dof_idx: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(v (D, 3), omega (D, 3)) of the body per unit rate of each chosen offset component:
    the roll axis Rz(dyaw) Ry(dpitch) e_x, the pitch axis Rz(dyaw) e_y and the yaw axis e_z."""
    cp, sp = np.cos(theta_full[4]), np.sin(theta_full[4])
    cy, sy = np.cos(theta_full[5]), np.sin(theta_full[5])
    axes = {3: (cy * cp, sy * cp, -sp), 4: (-sy, cy, 0.0), 5: (0.0, 0.0, 1.0)}
    v = np.zeros((len(dof_idx), 3))
    w = np.zeros((len(dof_idx), 3))
    for d, i in enumerate(dof_idx):
        if i < 3:
            v[d, i] = 1.0
        else:
            w[d] = axes[i]
    return v, w


@dataclass(frozen=True)
class StepRates:
    """The derivatives d/dtheta (D directions) of a :class:`StepEval`'s values: d_ratio
    (R, D), d_limits (Q, D), d_reach (K, D), d_ssm (E, D), d_com (D, 3); d_tau_grav (D, C, n),
    d_jac (D, C, 3, n), d_contact (D, C, 3), d_forces (D, C, 3) of the loaded legs."""

    d_ratio: np.ndarray
    d_limits: np.ndarray
    d_reach: np.ndarray
    d_ssm: np.ndarray
    d_com: np.ndarray
    d_tau_grav: np.ndarray
    d_jac: np.ndarray
    d_contact: np.ndarray
    d_forces: np.ndarray


@dataclass(frozen=True)
class StepEval:
    """Values at one offset; their derivatives d/dtheta (trailing axis D) are computed on
    first use (:attr:`rates`: an SQP's line search asks for values only).

    ratio (R,): signed tau/tau_max of the loaded legs' joints;
    limits (Q,): q - q_min and q_max - q of every instance (>= 0 feasible);
    reach (K,): 1 - margin - c2 (>= 0 feasible);
    ssm (E,): CoM distance to each support edge minus the required margin;
    forces (C, 3) N; tau (C, n) N m of the loaded legs; q (K, n); pose (7,);
    frames: the chain frames (for the LP); com (3,); tau_grav (C, n) N m and jac (C, 3, n)
    of the loaded legs. ``d_ratio``, ``d_limits``, ... read the :class:`StepRates`.
    """

    ratio: np.ndarray
    limits: np.ndarray
    reach: np.ndarray
    ssm: np.ndarray
    forces: np.ndarray
    tau: np.ndarray
    q: np.ndarray
    pose: np.ndarray
    frames: LegFrames
    com: np.ndarray
    tau_grav: np.ndarray
    jac: np.ndarray
    rates_fn: Callable[[], StepRates] = field(repr=False, compare=False)
    foot_residual_m: float = 0.0
    """Largest distance (m) of a leg instance's contact point from its target: a numerical
    branch IK that ends short of a target it cannot reach is not a feasible pose."""
    _memo: dict[str, StepRates] = field(default_factory=dict, repr=False, compare=False)

    @property
    def rates(self) -> StepRates:
        """The derivatives, computed once."""
        if "rates" not in self._memo:
            self._memo["rates"] = self.rates_fn()
        return self._memo["rates"]

    d_ratio = property(lambda self: self.rates.d_ratio)
    d_limits = property(lambda self: self.rates.d_limits)
    d_reach = property(lambda self: self.rates.d_reach)
    d_ssm = property(lambda self: self.rates.d_ssm)
    d_com = property(lambda self: self.rates.d_com)
    d_tau_grav = property(lambda self: self.rates.d_tau_grav)
    d_jac = property(lambda self: self.rates.d_jac)
    d_contact = property(lambda self: self.rates.d_contact)
    d_forces = property(lambda self: self.rates.d_forces)


class StepProblem:
    """The offset problem of one step (module docstring). ``extra`` lists the other waypoints of
    the stepping leg that must stay reachable, as contact targets (E, 3) with reference joint
    angles ``q_extra`` (E, n); ``ssm_extra`` indexes the extras at which the SSM must hold as
    well (the robot's CoM with the stepping leg at that waypoint instead: its drop, where a
    quadruped's CoM has moved with the swinging leg)."""

    def __init__(self, robot: Robot, ref_pose: np.ndarray, config_targets: np.ndarray,
                 q_config: np.ndarray, leg: int, dofs: tuple[str, ...],
                 extra_targets: np.ndarray, q_extra: np.ndarray, min_ssm_m: float = 0.05,
                 forces_model: str = "zero_interaction",
                 ssm_extra: tuple[int, ...] = ()) -> None:
        self.robot = robot
        self.ref_pose = np.asarray(ref_pose, float)
        self.dof_idx = check_dofs(dofs)
        self.dofs = tuple(dofs)
        self.leg = int(leg)
        n_legs = robot.n_legs
        n = robot.joints_per_leg
        self.closed_form = has_closed_form(robot)
        self.targets = np.concatenate([np.asarray(config_targets, float).reshape(n_legs, 3),
                                       np.asarray(extra_targets, float).reshape(-1, 3)])
        self.leg_index = np.concatenate([np.arange(n_legs),
                                         np.full(len(self.targets) - n_legs, self.leg - 1)])
        self.q_ref = np.concatenate([np.asarray(q_config, float).reshape(n_legs, n),
                                     np.asarray(q_extra, float).reshape(-1, n)])
        self.branch: Branch | NumericBranch = find_branch(robot, self.ref_pose, self.targets,
                                                          self.leg_index, self.q_ref)
        # the points the IK holds fixed in {W}: ATHLETE's ankles, else the foot frames
        self.ankles = (ankle_targets(robot, self.targets, self.leg_index) if self.closed_form
                       else foot_targets(robot, self.targets))
        self.loaded = np.array([i != self.leg - 1 for i in range(n_legs)])
        pts = self.targets[:n_legs][self.loaded]
        hull = convex_hull_ccw(pts[:, :2])
        a = pts[hull, :2]
        e = np.roll(a, -1, axis=0) - a
        self.edge_a = a
        self.edge_n = np.stack([-e[:, 1], e[:, 0]], axis=1) / np.linalg.norm(e, axis=1)[:, None]
        self.min_ssm_m = float(min_ssm_m)
        self.ssm_extra = tuple(int(e) for e in ssm_extra)
        self.forces_model = forces_model
        joints = np.arange(robot.n_joints).reshape(n_legs, -1)
        self.loaded_joints = joints[self.loaded].ravel()
        self.tau_max = robot.tau_max_nm[self.loaded_joints].reshape(-1, n)
        self.q_lo = robot.q_min_rad.reshape(n_legs, -1)[self.leg_index]
        self.q_hi = robot.q_max_rad.reshape(n_legs, -1)[self.leg_index]
        self._loaded_legs = np.flatnonzero(self.loaded)
        self._branch_ik = (BranchIK(robot, self.targets, self.leg_index, self.q_ref, self.branch)
                           if isinstance(self.branch, Branch) else None)

    @property
    def n_dof(self) -> int:
        """D, the number of optimised offset components."""
        return len(self.dof_idx)

    def full_offset(self, theta: np.ndarray) -> np.ndarray:
        """(6,) offset with zeros outside the DOF subset."""
        full = np.zeros(6)
        full[list(self.dof_idx)] = theta
        return full

    def _ssm_values(self, fr: LegFrames, com: np.ndarray) -> np.ndarray:
        """SSM constraint values (E S,) at the CoM of the configuration and of each
        ``ssm_extra`` waypoint (the stepping leg's links moved there)."""
        coms = [com]
        li = self.leg - 1
        m = self.robot.link_mass_kg[li] / self.robot.total_mass_kg
        for e in self.ssm_extra:
            coms.append(com + m @ (fr.link_com[self.robot.n_legs + e] - fr.link_com[li]))
        return np.concatenate([np.einsum("ei,ei->e", c[None, :2] - self.edge_a, self.edge_n)
                               for c in coms]) - self.min_ssm_m

    def _ssm_rates(self, rt: FrameRates, d_com: np.ndarray) -> np.ndarray:
        """SSM constraint rates (E S, D), in the order of :meth:`_ssm_values`."""
        d_coms = [d_com]
        li = self.leg - 1
        m = self.robot.link_mass_kg[li] / self.robot.total_mass_kg
        for e in self.ssm_extra:
            k = self.robot.n_legs + e
            d_coms.append(d_com + np.einsum("n,dni->di", m, rt.d_link_com[:, k]
                                            - rt.d_link_com[:, li]))
        return np.vstack([self.edge_n @ d[:, :2].T for d in d_coms])

    def evaluate(self, theta: np.ndarray) -> StepEval:
        """Values at offset ``theta`` (D,); their derivatives on first use."""
        robot = self.robot
        full = self.full_offset(np.asarray(theta, float))
        pose = offset_pose(self.ref_pose, full)
        if self._branch_ik is not None:
            q, c2 = self._branch_ik.solve(quat_matrix(pose[3:]), pose[:3])
        else:
            q, c2 = branch_ik(robot, pose, self.targets, self.leg_index, self.q_ref,
                              self.branch)
        fr = frames_at(robot, pose, q, self.leg_index)
        ld = self._loaded_legs
        com = fr.com
        zi = zero_interaction_at(fr.contact[ld], com, robot.weight_n)
        f = zi.forces
        tg = fr.gravity_torque[ld]
        jac = fr.jacobian[ld]
        tau = tg - np.einsum("cij,ci->cj", jac, f)
        limits = np.concatenate([(q - self.q_lo).ravel(),
                                 (self.q_hi - q).ravel()]) - LIMIT_MARGIN_RAD

        def rates() -> StepRates:
            v, w = twist_basis(full, self.dof_idx)
            qdot = (ik_rates(fr, v, w, c2) if self.closed_form
                    else numeric_ik_rates(fr, v, w, self.ankles, q, self.q_ref))
            rt = frame_rates(fr, v, w, qdot)
            d_com = robot_com_rate(robot, fr, rt, v, w)
            df = zi.rates(rt.d_contact[:, ld], d_com)
            d_tg = gravity_torque_rates(robot, fr, rt)[:, ld]
            d_jac = contact_jacobian_rates(fr, rt)[:, ld]
            d_tau = (d_tg - np.einsum("dcij,ci->dcj", d_jac, f)
                     - np.einsum("cij,dci->dcj", jac, df))
            dq = qdot.reshape(len(v), -1).T
            d_reach = -(reach_rates(robot, fr, rt.d_origins, self.ankles) if self.closed_form
                        else reach_measure_rates(fr, rt)).T
            return StepRates(d_ratio=(d_tau / self.tau_max[None]).reshape(len(v), -1).T,
                             d_limits=np.concatenate([dq, -dq]), d_reach=d_reach,
                             d_ssm=self._ssm_rates(rt, d_com), d_com=d_com, d_tau_grav=d_tg,
                             d_jac=d_jac, d_contact=rt.d_contact[:, ld], d_forces=df)

        return StepEval(ratio=(tau / self.tau_max).ravel(), limits=limits,
                        reach=1.0 - REACH_MARGIN - c2, ssm=self._ssm_values(fr, com), forces=f,
                        tau=tau, q=q, pose=pose, frames=fr, com=com, tau_grav=tg, jac=jac,
                        rates_fn=rates,
                        foot_residual_m=float(np.abs(fr.contact - self.targets).max()))
