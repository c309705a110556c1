"""Whole-robot statics of N poses in one call: kinematics, forces, sag, torques.

In: a :class:`~pipeline.robot.model.Robot`, base poses (N, 7), joint angles (N, J), and either
springs (the spring-mass model, with optional lift heights (N, L) m) or a loaded-foot mask
(N, L) for the zero-interaction (pseudo-inverse) solution. Out: :class:`PoseStatics`.

Torques are evaluated at the commanded pose (the thesis' practice; sag is millimetres) or,
with ``at_sagged_pose=True``, at the pose after sag (what a simulator's truth uses).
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
    """Statics of N samples. forces_world_n (N, L, 3) N; loaded (N, L) bool; tau_nm (N, J);
    tau_ratio (N, J); max_ratio (N,); critical_joint (N,) joint column; base_pose_used (N, 7)
    the pose the torques were evaluated at; compliant: the spring solution (None for pinv)."""

    forces_world_n: np.ndarray
    loaded: np.ndarray
    tau_nm: np.ndarray
    tau_ratio: np.ndarray
    max_ratio: np.ndarray
    critical_joint: np.ndarray
    base_pose_used: np.ndarray
    compliant: CompliantResult | None = None


def pose_statics(robot: Robot, base_pose: np.ndarray, q_rad: np.ndarray, *,
                 springs: Springs | None = None, lift_m: np.ndarray | None = None,
                 loaded: np.ndarray | None = None, at_sagged_pose: bool = False
                 ) -> PoseStatics:
    """Statics of N poses; give ``springs`` (spring-mass) or ``loaded`` (pseudo-inverse)."""
    q = np.atleast_2d(np.asarray(q_rad, dtype=float))
    pose = np.broadcast_to(np.atleast_2d(np.asarray(base_pose, dtype=float)), (len(q), 7))
    kin = leg_kinematics(robot, pose, q)
    assert kin.jacobian is not None and kin.gravity_torque_nm is not None
    compliant = None
    if springs is not None:
        compliant = solve_compliant(kin.contact_world_m, kin.com_world_m, robot.weight_n,
                                    springs, lift_m)
        forces = compliant.forces_world_n
        mask = compliant.in_contact
        pose_used = pose
        if at_sagged_pose:
            pose_used = apply_sag(pose, kin.com_world_m, compliant.sag_translation_m,
                                  compliant.sag_rotvec_rad)
            kin = leg_kinematics(robot, pose_used, q)
            assert kin.jacobian is not None and kin.gravity_torque_nm is not None
    elif loaded is not None:
        mask = np.array(np.broadcast_to(np.asarray(loaded, bool), (len(q), robot.n_legs)))
        forces = zero_interaction_forces(kin.contact_world_m, kin.com_world_m, robot.weight_n,
                                         mask)
        pose_used = pose
    else:
        raise InputValueError("pose_statics needs springs (spring-mass) or loaded (pseudo-inverse)")
    assert kin.jacobian is not None and kin.gravity_torque_nm is not None
    tau = joint_torques(kin.gravity_torque_nm, kin.jacobian, forces)
    ratio = torque_ratios(tau, robot.tau_max_nm)
    crit = critical_joint(ratio, mask, robot.joints_per_leg)
    return PoseStatics(forces_world_n=forces, loaded=mask, tau_nm=tau, tau_ratio=ratio,
                       max_ratio=crit.max_ratio, critical_joint=crit.joint_index,
                       base_pose_used=np.array(pose_used), compliant=compliant)
