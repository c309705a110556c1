"""Whole-robot statics of N poses in one call: kinematics, forces, sag, torques.

In: a :class:`~pipeline.robot.model.Robot`, base poses (N, 7), joint angles (N, J), and either
springs (the spring-mass model of thesis §2.2.2, with optional lift heights (N, L) m) or a
loaded-foot mask (N, L) for the zero-interaction (pseudo-inverse) solution of §2.2.1.
Out: :class:`PoseStatics` -- forces, torques (eq. 2.19, tau = tau_grav - J^T f) and the one
geometry they were computed at (contact points, centre of mass, Jacobians, gravity torques).

With springs the torques are evaluated at the pose after sag (the default, and what the
simulator's truth uses: the sag of ATHLETE on 4 kgf/mm tires is 37-61 mm vertical and ~27 mm
horizontal, enough to move the torque ratios by a few per cent) or, with
``at_sagged_pose=False``, at the commanded pose (the thesis' rigid-body practice). The geometry
returned is the one the forces balance at: with springs the spring model's displaced contact
points ``R (p - c) + c + d`` and centre of mass ``c + d`` (eqs. 2.5-2.6 hold there to the
solver's tolerance, so a later LP that pins the normal forces, §6.4.1, stays feasible), and the
Jacobians and gravity torques of the sagged pose; without springs the commanded pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.errors import InputValueError
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.statics.compliant import CompliantResult, apply_sag, solve_compliant
from pipeline.statics.pseudoinverse import zero_interaction_forces
from pipeline.statics.springs import Springs
from pipeline.statics.torques import critical_joint, joint_torques, torque_ratios


@dataclass(frozen=True)
class PoseStatics:
    """Statics of N samples (L feet, J joints, n per leg); vectors in {W}.

    forces_world_n (N, L, 3) N (ground on robot; NaN where ``ok`` is False); loaded (N, L)
    bool; tau_nm (N, J) N m (NaN where ``ok`` is False); tau_ratio (N, J); max_ratio (N,);
    critical_joint (N,) joint column; base_pose_used (N, 7) the pose the torques were evaluated at;
    contact_world_m (N, L, 3) m and com_world_m (N, 3) m: where the forces balance;
    jacobian (N, L, 3, n) m/rad and gravity_torque_nm (N, L, n) N m at ``base_pose_used``;
    ok (N,) bool: a force solution exists (False only with ``on_failure="flag"``: the spring
    solution tips, or loads a foot the caller's ``loaded`` mask says is off the ground);
    compliant: the spring solution (None for the pseudo-inverse).
    """

    forces_world_n: np.ndarray
    loaded: np.ndarray
    tau_nm: np.ndarray
    tau_ratio: np.ndarray
    max_ratio: np.ndarray
    critical_joint: np.ndarray
    base_pose_used: np.ndarray
    contact_world_m: np.ndarray
    com_world_m: np.ndarray
    jacobian: np.ndarray
    gravity_torque_nm: np.ndarray
    ok: np.ndarray
    compliant: CompliantResult | None = None


def pose_statics(robot: Robot, base_pose: np.ndarray, q_rad: np.ndarray, *,
                 springs: Springs | None = None, lift_m: np.ndarray | None = None,
                 loaded: np.ndarray | None = None, at_sagged_pose: bool = True,
                 on_failure: str = "raise") -> PoseStatics:
    """Statics of N poses; give ``springs`` (spring-mass) or ``loaded`` (pseudo-inverse).

    With springs, ``loaded`` (optional) is the expected contact set: a sample whose spring
    solution loads other feet is flagged (``ok`` False) with ``on_failure="flag"``; with
    ``"raise"`` a sample without a stable spring solution raises
    :class:`~pipeline.errors.StaticsError` (see
    :func:`~pipeline.statics.compliant.solve_compliant`).
    """
    q = np.atleast_2d(np.asarray(q_rad, dtype=float))
    pose = np.broadcast_to(np.atleast_2d(np.asarray(base_pose, dtype=float)), (len(q), 7))
    kin = leg_kinematics(robot, pose, q)
    assert kin.jacobian is not None and kin.gravity_torque_nm is not None
    compliant = None
    contacts, com = kin.contact_world_m, kin.com_world_m
    ok = np.ones(len(q), bool)
    if springs is not None:
        compliant = solve_compliant(kin.contact_world_m, kin.com_world_m, robot.weight_n,
                                    springs, lift_m, on_failure=on_failure)
        ok = compliant.converged.copy()
        mask = compliant.in_contact
        if loaded is not None:
            want = np.broadcast_to(np.asarray(loaded, bool), mask.shape)
            ok &= np.all(mask == want, axis=1)
        forces = np.where(ok[:, None, None], compliant.forces_world_n, np.nan)
        pose_used = np.array(pose)
        if at_sagged_pose:
            good = compliant.converged
            pose_used[good] = apply_sag(pose[good], kin.com_world_m[good],
                                        compliant.sag_translation_m[good],
                                        compliant.sag_rotvec_rad[good])
            contacts = np.where(good[:, None, None], compliant.contact_after_m, contacts)
            com = np.where(good[:, None], com + compliant.sag_translation_m, com)
            kin = leg_kinematics(robot, pose_used, q)
            assert kin.jacobian is not None and kin.gravity_torque_nm is not None
    elif loaded is not None:
        mask = np.array(np.broadcast_to(np.asarray(loaded, bool), (len(q), robot.n_legs)))
        forces = zero_interaction_forces(kin.contact_world_m, kin.com_world_m, robot.weight_n,
                                         mask)
        pose_used = np.array(pose)
    else:
        raise InputValueError("pose_statics needs springs (spring-mass) or loaded (pseudo-inverse)")
    assert kin.jacobian is not None and kin.gravity_torque_nm is not None
    # a flagged sample (ok False) has no forces: its torques are NaN, not an error
    tau = joint_torques(kin.gravity_torque_nm, kin.jacobian,
                        np.where(ok[:, None, None], forces, 0.0))
    tau[~ok] = np.nan
    ratio = torque_ratios(tau, robot.tau_max_nm)
    crit = critical_joint(ratio, mask, robot.joints_per_leg)
    return PoseStatics(forces_world_n=forces, loaded=mask, tau_nm=tau, tau_ratio=ratio,
                       max_ratio=crit.max_ratio, critical_joint=crit.joint_index,
                       base_pose_used=pose_used, contact_world_m=contacts, com_world_m=com,
                       jacobian=kin.jacobian, gravity_torque_nm=kin.gravity_torque_nm, ok=ok,
                       compliant=compliant)
