"""Joint torques from contact forces (thesis section 2.3, eqs. 2.15-2.19) and torque ratios.

In: gravity torques (N, L, n) N m and contact Jacobians (N, L, 3, n) m/rad from
:mod:`pipeline.robot.kinematics`, contact forces (N, L, 3) N in {W}, tau_max (J,) N m.
Out: joint torques (N, J) N m, torque ratios (N, J), the critical joint of each sample.

Sign convention, used everywhere in swaylab: tau is the torque the motor must apply to hold
the pose, tau = tau_grav(q) - J^T(q) F, for ground reaction F on the foot (docs/conventions.md).
Hand check (tests/statics/test_torques.py): a leg stretched horizontally along +x with its
pitch axis along +y and a foot force F_z up at distance L needs tau = +L F_z from that
joint (the ground pushes the foot up, i.e. tries to turn the joint negatively), and its
own link of mass m at distance l_c needs -m g l_c.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.errors import InputValueError


def joint_torques(gravity_torque_nm: np.ndarray, jacobian: np.ndarray,
                  forces_world_n: np.ndarray) -> np.ndarray:
    """tau = tau_grav - J^T F, flattened leg-major to (N, J) N m (eq. 2.19 with eq. 2.15)."""
    if not np.isfinite(forces_world_n).all():
        raise InputValueError("contact forces contain NaN or inf; solve the statics first")
    tau = gravity_torque_nm - np.einsum("nlkj,nlk->nlj", jacobian, forces_world_n)
    return tau.reshape(tau.shape[0], -1)


def torque_ratios(tau_nm: np.ndarray, tau_max_nm: np.ndarray) -> np.ndarray:
    """tau% = |tau / tau_max| per joint, (N, J)."""
    return np.abs(tau_nm) / tau_max_nm


@dataclass(frozen=True)
class CriticalJoint:
    """Per sample: the largest torque ratio over the joints of loaded legs.

    max_ratio : (N,) the pose's cost, max over loaded-leg joints of |tau/tau_max|.
    joint_index : (N,) its column in the robot's joint order.
    """

    max_ratio: np.ndarray
    joint_index: np.ndarray


def critical_joint(tau_ratio: np.ndarray, loaded: np.ndarray, joints_per_leg: int
                   ) -> CriticalJoint:
    """Cost of each pose (docs/conventions.md): max ratio over the joints of loaded legs.

    ``tau_ratio`` (N, J); ``loaded`` (N, L) bool. Samples with no loaded leg fall back to
    all joints.
    """
    mask = np.repeat(np.asarray(loaded, dtype=bool), joints_per_leg, axis=1)
    none = ~mask.any(axis=1)
    mask[none] = True
    masked = np.where(mask, tau_ratio, -np.inf)
    idx = np.argmax(masked, axis=1)
    return CriticalJoint(max_ratio=masked[np.arange(len(idx)), idx], joint_index=idx)
