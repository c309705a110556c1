"""The sway optimiser's IK interface for legs without a closed form: a branch, the solution on
it, a reach measure, and the exact joint rates that keep the feet fixed while the body moves.

In: a :class:`~pipeline.robot.model.Robot`, one base pose (7,), contact targets (K, 3) {W} m
of K leg instances (``leg_index`` (K,) 0-based), reference angles (K, n) rad; for the rates the
instances' :class:`~pipeline.robot.kinematics_rates.LegFrames` at the solution and D body
twists ``v``, ``omega`` (D, 3) (m/s, rad/s per unit offset). Out: :class:`NumericBranch`
(:func:`numeric_find_branch`), joint angles (K, n) rad and reach measures (K,)
(:func:`numeric_branch_ik`), joint rates (D, K, n) (:func:`numeric_ik_rates`) and reach
measure rates (D, K) (:func:`reach_measure_rates`).

Branch: the DLS solution (:mod:`pipeline.robot.ik_numeric`, joint limits off so the solution
is continuous in the body pose, the limits being the optimiser's constraints) nearest q_ref at
the reference pose; every later solve is warm-started there, without restarts, so it stays on
that branch.

Reach measure rho = 1 - sigma_min(J) / sigma_max(J), J (3, n) the foot Jacobian (the inverse
condition number, Salisbury and Craig's dexterity): dimensionless, invariant to the body
rotation, 1 at every singular configuration (the stretched knee that bounds the workspace,
and a foot on a hip axis) where -J^+ (the rates below) blows up, and about 0.5..0.8 in a
comfortable stance. The optimiser keeps rho <= 1 - REACH_MARGIN (0.98): a condition number
below 50 (for a two-link knee of equal links, about 6 deg from straight; ATHLETE's c2 <= 0.98
keeps its knee 11.5 deg from straight). Its rate: d sigma_i = u_i^T dJ v_i (singular vectors
of J), dJ_k = d a_k x (p - o_k) + a_k x (d p - d o_k).

Rates (thesis §4.4: J dq = -d contact / d offset). The foot target t is fixed in {W}; a body
twist moves it in {R} by -R^T b, b = v + omega x (t - p_base). Differentiating the IK's
fixed point exactly, with T_jk = d J_j / d q_k (= a_k x J_j for k <= j, a_j x J_k for k > j,
revolute chains):
* n <= 3 (least squares, J^T e = 0 with e = t - p_foot): (J^T J - E) dq = -J^T b with
  E_jk = e . T_jk; for a reached target (e = 0, n = 3) this is dq = -J^-1 b;
* n > 3 (the solution nearest q_ref: q - q_ref = J^T mu, p_foot = t):
  [H  -J^T; J  0] [dq; dmu] = [0; -b],  H = I - sum_i mu_i T_i,  mu = (J J^T)^-1 J (q - q_ref);
  at q = q_ref this is the pseudo-inverse rate dq = -J^+ b.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.robot.ik_numeric import foot_and_jacobian, solve_dls
from pipeline.robot.kinematics import cross3
from pipeline.robot.kinematics_rates import FrameRates, LegFrames
from pipeline.robot.model import Robot
from pipeline.robot.rotations import check_base_pose


@dataclass(frozen=True)
class NumericBranch:
    """q_rad (K, n): the IK solution nearest the reference at the reference pose (the warm
    start of every solve on this branch)."""

    q_rad: np.ndarray


def numeric_find_branch(robot: Robot, base_pose: np.ndarray, targets: np.ndarray,
                        leg_index: np.ndarray, q_ref: np.ndarray) -> NumericBranch:
    """The branch nearest ``q_ref`` (K, n) at ``base_pose`` (7,) for contact targets (K, 3)."""
    out = solve_dls(robot, base_pose, np.asarray(targets, float)[None], leg_index,
                    np.asarray(q_ref, float)[None], limits=False)
    return NumericBranch(q_rad=out.q[0])


def numeric_branch_ik(robot: Robot, base_pose: np.ndarray, targets: np.ndarray,
                      leg_index: np.ndarray, q_ref: np.ndarray, branch: NumericBranch
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (K, n) rad (unclipped) and reach measures (K,) on ``branch``."""
    pose = check_base_pose(base_pose)
    out = solve_dls(robot, pose, np.asarray(targets, float)[None], leg_index,
                    np.asarray(q_ref, float)[None], branch.q_rad[None], limits=False,
                    restarts=False)
    _, jac = foot_and_jacobian(robot, pose, out.q, np.asarray(leg_index, dtype=int))
    return out.q[0], reach_measure(jac[0])


def reach_measure(jac: np.ndarray) -> np.ndarray:
    """(...,) rho = 1 - sigma_min / sigma_max of foot Jacobians (..., 3, n)."""
    s = np.linalg.svd(jac, compute_uv=False)
    return np.asarray(1.0 - s[..., -1] / s[..., 0])


def foot_jacobian(fr: LegFrames) -> np.ndarray:
    """(K, 3, n) Jacobians of the foot-frame origins (not the contact points), {W}, m/rad."""
    return cross3(fr.axes, fr.foot[:, None, :] - fr.origins).transpose(0, 2, 1)


def jacobian_derivatives(fr: LegFrames, jac: np.ndarray) -> np.ndarray:
    """(K, 3, n, n) T[:, :, j, k] = d J_j / d q_k of the foot Jacobians ``jac`` (K, 3, n)
    (module docstring)."""
    axes = fr.axes  # (K, n, 3)
    cols = jac.transpose(0, 2, 1)  # (K, n, 3): J_j
    n = axes.shape[1]
    a_k_x_j = cross3(axes[:, None, :, :], cols[:, :, None, :])  # [j, k] = a_k x J_j
    a_j_x_k = cross3(axes[:, :, None, :], cols[:, None, :, :])  # [j, k] = a_j x J_k
    lower = np.tril(np.ones((n, n), dtype=bool))  # k <= j
    t = np.where(lower[None, :, :, None], a_k_x_j, a_j_x_k)  # (K, n, n, 3)
    return np.asarray(t.transpose(0, 3, 1, 2))


def _solve(mat: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solutions (D, K, m) of mat (K, m, m) x = rhs (D, K, m); least squares if singular."""
    try:
        return np.linalg.solve(mat[None], rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        return np.einsum("kij,dkj->dki", np.linalg.pinv(mat, rcond=1e-12), rhs)


def numeric_ik_rates(fr: LegFrames, v: np.ndarray, omega: np.ndarray,
                     foot_target_m: np.ndarray, q: np.ndarray, q_ref: np.ndarray
                     ) -> np.ndarray:
    """(D, K, n) joint rates keeping the foot targets (K, 3) {W} (foot-frame origins:
    :func:`pipeline.robot.ik_numeric.foot_targets`) fixed while the body moves with the
    twists ``v``, ``omega`` (D, 3), at the solution ``q`` (K, n) of the reference ``q_ref``
    (module docstring)."""
    jac = foot_jacobian(fr)
    k_count, _, n = jac.shape
    tens = jacobian_derivatives(fr, jac)
    b = v[:, None, :] + cross3(omega[:, None, :], foot_target_m[None] - fr.base_pos)  # (D, K, 3)
    if n <= 3:
        e = foot_target_m - fr.foot
        mat = np.einsum("kij,kil->kjl", jac, jac) - np.einsum("ki,kijl->kjl", e, tens)
        return -_solve(mat, np.einsum("kij,dki->dkj", jac, b))
    mu = np.linalg.solve(np.einsum("kij,klj->kil", jac, jac),
                         np.einsum("kij,kj->ki", jac, q - q_ref)[..., None])[..., 0]
    kkt = np.zeros((k_count, n + 3, n + 3))
    kkt[:, :n, :n] = np.eye(n) - np.einsum("ki,kijl->kjl", mu, tens)
    kkt[:, :n, n:] = -jac.transpose(0, 2, 1)
    kkt[:, n:, :n] = jac
    rhs = np.zeros((len(v), k_count, n + 3))
    rhs[:, :, n:] = -b
    return _solve(kkt, rhs)[:, :, :n]


def reach_measure_rates(fr: LegFrames, rt: FrameRates) -> np.ndarray:
    """(D, K) rates of :func:`reach_measure` of the foot Jacobians along the frame rates
    ``rt`` (:func:`pipeline.robot.kinematics_rates.frame_rates` with the IK's joint rates)."""
    jac = foot_jacobian(fr)
    u, s, vt = np.linalg.svd(jac)
    lever = fr.foot[:, None, :] - fr.origins  # (K, n, 3)
    d_lever = rt.d_foot[:, :, None, :] - rt.d_origins  # (D, K, n, 3)
    d_jac = (cross3(rt.d_axes, lever[None]) + cross3(fr.axes[None], d_lever)
             ).transpose(0, 1, 3, 2)  # (D, K, 3, n)
    m = s.shape[-1] - 1
    d_max = np.einsum("ki,dkij,kj->dk", u[:, :, 0], d_jac, vt[:, 0, :])
    d_min = np.einsum("ki,dkij,kj->dk", u[:, :, m], d_jac, vt[:, m, :])
    s_max, s_min = s[:, 0], s[:, m]
    return np.asarray(-(d_min * s_max - s_min * d_max) / s_max**2)

