"""Batched numerical inverse kinematics of any serial leg: damped least squares (DLS).

In: a :class:`~pipeline.robot.model.Robot` whose legs have n = 2..7 revolute joints, base
poses (M, 7) (x y z qx qy qz qw of {R} in {W}), contact-point targets (M, K, 3) in {W}, m, of
K *leg instances* (``leg_index`` (K,) 0-based: which robot leg each is), reference joint
angles (M, K, n) rad and optionally initial angles (M, K, n) rad (the warm start; default
the reference). Out: a :class:`DLSResult`: joint angles (M, K, n) rad and the remaining
foot-position residual (M, K), m; or, from :func:`numeric_leg_ik`, the angles of every
sample with unreachable targets raised as :class:`~pipeline.errors.UnreachableError`.

The contact point is the foot frame's origin minus the foot (wheel or sphere) radius along
world z (:mod:`pipeline.robot.kinematics`), so the IK places the foot frame's origin at the
target raised by that radius; the foot's orientation is free (point contact).

One iteration, for every instance at once (thesis §4.4: J dq = d contact), with the foot
Jacobian J (3, n) = [a_k x (p_foot - o_k)] in {W} from the batched kernel
:func:`pipeline.robot.kinematics.chunk_kernel` and the error e = target - p_foot:

    dq = J^T (J J^T + lambda^2 I)^-1 e + (I - J^T (J J^T)^-1 J) z,
    lambda^2 = |e|^2 + LAMBDA0_M^2.

Legs with n <= 3 use z = 0 (plain DLS; for n < 3 it converges to the least-squares point,
J^T e = 0, whose residual is reported); redundant legs (n > 3) use z = PULL_GAIN (q_ref - q),
the pull toward the reference projected on the null space of J: the fixed point (e = 0,
null-space part of z = 0) is the joint vector nearest q_ref (Euclidean, rad) that reaches
the target (KKT: q - q_ref in the row space of J). The error-scaled damping
(Sugihara's Levenberg-Marquardt choice) keeps steps bounded near singular (stretched)
configurations and vanishes at the solution, so convergence is quadratic there; each step is
also capped at MAX_STEP_RAD per joint. With ``limits`` the joints are clamped to their range
after every step, and a joint at a limit that the step would push beyond is frozen (its
Jacobian column removed) for that step: the step then uses the free joints only.

Instances not reached (residual > POLISH_M) from the warm start are continued, leg by leg,
without the null-space pull (which can cycle where q_ref is far from every solution) from
where they stopped; those still beyond REACH_TOL_M are restarted from fixed seeds spread over
the joint ranges (the first that reaches wins; such a redundant leg's solution is then not the
one nearest q_ref). Batched over samples and legs with numpy; the loop runs over iterations
(at most MAX_ITER, MAX_ITER_REDUNDANT for n > 3) and seeds, never over samples; rows that
converged leave the batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.errors import UnreachableError
from pipeline.robot.kinematics import chunk_kernel, cross3
from pipeline.robot.model import Robot
from pipeline.robot.rotations import check_base_pose

REACH_TOL_M = 1e-6
"""A target counts as reached when the foot frame ends within this distance of it (m);
otherwise :func:`numeric_leg_ik` raises UnreachableError. Converged solutions are far inside
it (the iteration stops at CONVERGED_M)."""
CONVERGED_M = 1e-11
"""Foot-position error (m) at which an instance stops iterating."""
POLISH_M = 1e-10
"""Instances the pulled iteration leaves farther than this (m) from their target get plain
DLS steps from there (the task converges quadratically; the null space moves little)."""
NULL_STEP_RAD = 1e-12
"""Redundant (and n < 3) legs also stop when the step is below this (rad): the null-space
pull (least-squares point) has converged."""
LAMBDA0_M = 1e-7
"""Damping floor (m): keeps J J^T + lambda^2 I invertible at an exactly singular pose."""
PULL_GAIN = 0.5
"""Redundant legs: fraction of the way to the reference taken in the null space per step
(1 would be Gauss-Newton on the KKT conditions, which diverges where the constraint surface
curves strongly relative to the distance to q_ref; 1/2 converges linearly for the
curvatures met in practice)."""
MAX_NULL_STEP_RAD = 0.2
"""Largest null-space change of one joint per iteration, rad (its curvature error must stay
small against the task step that follows)."""
PROJECTOR_EPS_M2 = 1e-14
"""Regularisation (m^2) of J J^T in the null-space projector I - J^T (J J^T)^-1 J."""
MAX_STEP_RAD = 0.5
"""Largest change of one joint in one iteration, rad."""
MAX_ITER = 60
"""Iterations per start (quadratic convergence needs < 10 from a nearby warm start)."""
MAX_ITER_REDUNDANT = 150
"""Iterations per start of a redundant leg (the null-space pull converges linearly, and a
clamped redundant chain may need more from a distant seed)."""
N_SEEDS = 32
"""Restarts tried for instances the warm start does not reach."""
BLOCK_ROWS = 4096
"""Samples solved together (bounds the temporary memory for very long inputs)."""
_LIMIT_EPS = 1e-12


@dataclass(frozen=True)
class DLSResult:
    """q (M, K, n) rad; residual_m (M, K): |p_foot - foot target| at the end, m."""

    q: np.ndarray
    residual_m: np.ndarray


def foot_targets(robot: Robot, contact_world_m: np.ndarray) -> np.ndarray:
    """(..., 3) foot-frame origins in {W} whose contact points are ``contact_world_m``
    (..., 3): raised by the foot radius along world z."""
    out = np.array(contact_world_m, dtype=float)
    out[..., 2] += robot.wheel_radius_m
    return out


def foot_and_jacobian(robot: Robot, pose: np.ndarray, q: np.ndarray, leg_index: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Foot-frame origins (M, K, 3) m and their Jacobians (M, K, 3, n) m/rad in {W}:
    column k = a_k x (p_foot - o_k), for checked poses (M, 7) and angles (M, K, n)."""
    m = q.shape[0]
    o = chunk_kernel(robot, pose, q.reshape(m, -1), False, False, True, leg_index=leg_index)
    foot = o["foot"]
    jac = cross3(o["axes"], foot[:, :, None, :] - o["origins"]).transpose(0, 1, 3, 2)
    return foot, jac


def dls_step(jac: np.ndarray, err: np.ndarray, pull: np.ndarray | None, free: np.ndarray
             ) -> np.ndarray:
    """One damped step (..., n) (module docstring) for Jacobians (..., 3, n), errors (..., 3),
    null-space pulls z (..., n) or None, and free-joint masks (..., n) (frozen joints get no
    step)."""
    jf = jac * free[..., None, :]
    jjt = np.einsum("...ik,...jk->...ij", jf, jf)
    lam2 = np.einsum("...i,...i->...", err, err) + LAMBDA0_M**2
    y = np.linalg.solve(jjt + lam2[..., None, None] * np.eye(3), err[..., None])[..., 0]
    step = np.einsum("...ik,...i->...k", jf, y)
    if pull is not None:
        z = pull * free
        w = np.linalg.solve(jjt + PROJECTOR_EPS_M2 * np.eye(3),
                            np.einsum("...ik,...k->...i", jf, z)[..., None])[..., 0]
        null = z - np.einsum("...ik,...i->...k", jf, w)
        big = np.abs(null).max(axis=-1, keepdims=True)
        step = step + null * np.minimum(1.0, MAX_NULL_STEP_RAD / np.maximum(big, 1e-300))
    big = np.abs(step).max(axis=-1, keepdims=True)
    return np.asarray(step * np.minimum(1.0, MAX_STEP_RAD / np.maximum(big, 1e-300)))


def _iterate(robot: Robot, pose: np.ndarray, target: np.ndarray, leg_index: np.ndarray,
             q_ref: np.ndarray, q: np.ndarray, lo: np.ndarray, hi: np.ndarray,
             limits: bool, pull: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """DLS from ``q`` (M, K, n) toward foot targets (M, K, 3); limits lo, hi (K, n); the
    null-space pull toward ``q_ref`` for redundant legs when ``pull``. Returns the angles and
    residuals (M, K); rows leave the batch once every instance in them has converged."""
    n = q.shape[2]
    q = q.copy()
    res = np.full(q.shape[:2], np.inf)
    act = np.arange(len(q))
    for _ in range(MAX_ITER_REDUNDANT if n > 3 else MAX_ITER):
        qa = q[act]
        foot, jac = foot_and_jacobian(robot, pose[act], qa, leg_index)
        err = target[act] - foot
        res[act] = np.linalg.norm(err, axis=2)
        z = PULL_GAIN * (q_ref[act] - qa) if pull and n > 3 else None
        free = np.ones_like(qa)
        step = dls_step(jac, err, z, free)
        if limits:
            blocked = ((qa <= lo + _LIMIT_EPS) & (step < 0)) | ((qa >= hi - _LIMIT_EPS)
                                                                 & (step > 0))
            if blocked.any():
                step = dls_step(jac, err, z, (~blocked).astype(float))
        q_new = qa + step
        if limits:
            q_new = np.clip(q_new, lo, hi)
        moved = np.abs(q_new - qa).max(axis=2)
        still = moved <= NULL_STEP_RAD  # converged null space / least-squares point, or stuck
        done = still | ((res[act] <= CONVERGED_M) & (n <= 3))
        q[act] = q_new
        act = act[~done.all(axis=1)]
        if not len(act):
            break
    if len(act):
        foot, _ = foot_and_jacobian(robot, pose[act], q[act], leg_index)
        res[act] = np.linalg.norm(target[act] - foot, axis=2)
    return q, res


def seed_angles(lo: np.ndarray, hi: np.ndarray, s: int) -> np.ndarray:
    """Seed ``s`` (n,) of the restarts: a fixed low-discrepancy point (golden-ratio sequence,
    a different irrational step per joint) in the joint ranges lo, hi (n,) rad, the ranges
    cut to [-pi, pi] where wider (a revolute joint repeats every 2 pi)."""
    lo_c = np.maximum(lo, -np.pi)
    hi_c = np.minimum(hi, np.pi)
    lo_c, hi_c = np.where(lo_c < hi_c, lo_c, lo), np.where(lo_c < hi_c, hi_c, hi)
    steps = np.sqrt(np.array([2.0, 3.0, 5.0, 7.0, 11.0, 13.0, 17.0]))[: len(lo)]
    u = np.mod(0.5 + (s + 1) * steps, 1.0)
    return np.asarray(lo_c + u * (hi_c - lo_c))


def solve_dls(robot: Robot, base_pose: np.ndarray, contact_world_m: np.ndarray,
              leg_index: np.ndarray, q_ref_rad: np.ndarray, q_init_rad: np.ndarray | None = None,
              limits: bool = True, restarts: bool = True) -> DLSResult:
    """Batched DLS IK (module docstring) of K leg instances at M base poses.

    ``base_pose`` (M, 7) or (7,); ``contact_world_m`` (M, K, 3) {W} m; ``leg_index`` (K,)
    0-based; ``q_ref_rad`` and ``q_init_rad`` (M, K, n) or broadcastable, rad. ``limits``:
    keep every joint inside [q_min, q_max] (False: unconstrained, for the continuous branch
    of the sway optimiser); ``restarts``: restart unreached instances from the seeds (False:
    they stay where the warm-started iteration ended, continuous in the targets). Never
    raises for an unreachable target: see ``residual_m``.
    """
    li = np.asarray(leg_index, dtype=int)
    n = robot.joints_per_leg
    target = foot_targets(robot, np.asarray(contact_world_m, dtype=float))
    m = target.shape[0]
    pose = check_base_pose(base_pose)
    pose = np.ascontiguousarray(np.broadcast_to(pose, (m, 7)))
    q_ref = np.broadcast_to(np.asarray(q_ref_rad, dtype=float), (m, len(li), n))
    q0 = q_ref if q_init_rad is None else np.broadcast_to(
        np.asarray(q_init_rad, dtype=float), (m, len(li), n))
    lo = robot.q_min_rad.reshape(robot.n_legs, n)[li]
    hi = robot.q_max_rad.reshape(robot.n_legs, n)[li]
    if not limits:
        lo, hi = np.full_like(lo, -np.inf), np.full_like(hi, np.inf)
        lo_seed = robot.q_min_rad.reshape(robot.n_legs, n)[li]
        hi_seed = robot.q_max_rad.reshape(robot.n_legs, n)[li]
    else:
        lo_seed, hi_seed = lo, hi
    q = np.empty((m, len(li), n))
    res = np.empty((m, len(li)))
    for start in range(0, m, BLOCK_ROWS):
        rows = slice(start, min(start + BLOCK_ROWS, m))
        q0_b = np.clip(q0[rows], lo, hi) if limits else q0[rows]
        q[rows], res[rows] = _iterate(robot, pose[rows], target[rows], li, q_ref[rows], q0_b,
                                      lo, hi, limits)
    if restarts:
        _restart(robot, pose, target, li, q_ref, q, res, (lo, hi), (lo_seed, hi_seed), limits)
    return DLSResult(q=q, residual_m=res)


def _restart(robot: Robot, pose: np.ndarray, target: np.ndarray, li: np.ndarray,
             q_ref: np.ndarray, q: np.ndarray, res: np.ndarray,
             bounds: tuple[np.ndarray, np.ndarray], seed_bounds: tuple[np.ndarray, np.ndarray],
             limits: bool) -> None:
    """Restart the unreached instances (in place) without the null-space pull: every
    instance farther than POLISH_M from where it stopped, then those still farther than
    REACH_TOL_M from each seed in turn, except those whose target lies beyond the chain's
    reach (:func:`beyond_chain`: no seed can reach it). Each pass is one batch over the rows
    and leg-instance columns with an unreached instance; only those instances take its
    result, where it is nearer the target."""
    lo, hi = bounds
    hopeless = beyond_chain(robot, pose, target, li)
    n = q.shape[2]
    for s in range(-1, N_SEEDS):
        fail = res > (POLISH_M if s < 0 else REACH_TOL_M)
        if s >= 0:
            fail &= ~hopeless
        rows = np.flatnonzero(fail.any(axis=1))
        if not len(rows):
            break
        cols = np.flatnonzero(fail[rows].any(axis=0))
        sub = np.ix_(rows, cols)
        seed = q[sub] if s < 0 else np.broadcast_to(
            np.stack([seed_angles(seed_bounds[0][k], seed_bounds[1][k], s) for k in cols]),
            (len(rows), len(cols), n))
        q_s, r_s = _iterate(robot, pose[rows], target[sub], li[cols], q_ref[sub], seed,
                            lo[cols], hi[cols], limits, pull=False)
        r_i, c_i = np.nonzero(fail[sub] & (r_s < res[sub]))
        q[rows[r_i], cols[c_i]] = q_s[r_i, c_i]
        res[rows[r_i], cols[c_i]] = r_s[r_i, c_i]


def beyond_chain(robot: Robot, pose: np.ndarray, foot_target: np.ndarray, li: np.ndarray
                 ) -> np.ndarray:
    """(M, K) bool: foot-frame targets (M, K, 3) {W} m farther than REACH_TOL_M beyond the
    chain reach (:func:`chain_reach_m`) of their legs ``li`` (K,) from the first joint at the
    checked poses (M, 7): no joint angles reach them (the triangle inequality), so restarts
    are skipped and their residual exceeds REACH_TOL_M whatever the iteration did."""
    first = chunk_kernel(robot, pose, np.zeros((len(pose), len(li) * robot.joints_per_leg)),
                         False, False, True, leg_index=li)["origins"][:, :, 0]
    chain = np.array([chain_reach_m(robot, int(k)) for k in li])
    return np.asarray(np.linalg.norm(foot_target - first, axis=2) > chain + REACH_TOL_M)


def reach_ik(robot: Robot, base_pose: np.ndarray, contact_world_m: np.ndarray,
             q_ref_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every leg's joint angles (N, J) rad within limits for contact targets (N, L, 3) {W} m
    at base poses (N, 7) or (7,), and the legs (N, L) bool that cannot reach theirs (those
    keep ``q_ref_rad`` (N, J) or (J,), the warm start): one batched :func:`solve_dls` of all
    N x L instances (restarts included), a target counted reached within REACH_TOL_M, as by
    :func:`numeric_leg_ik`, which raises instead; a non-finite target is unreachable. Never
    raises for a target."""
    contact = np.array(contact_world_m, dtype=float)
    n_s, n_legs, n = contact.shape[0], robot.n_legs, robot.joints_per_leg
    q_ref = np.array(np.broadcast_to(np.asarray(q_ref_rad, float), (n_s, robot.n_joints)))
    finite = np.isfinite(contact).all(axis=2)
    contact[~finite] = 0.0
    out = solve_dls(robot, base_pose, contact, np.arange(n_legs),
                    q_ref.reshape(n_s, n_legs, n), limits=True)
    bad = ~finite | ~(out.residual_m <= REACH_TOL_M)
    q = np.where(bad[:, :, None], q_ref.reshape(n_s, n_legs, n), out.q)
    return q.reshape(n_s, robot.n_joints), bad


KNEE_SAMPLES = 2001
"""Samples of the last joint's range in :func:`knee_reach_m`."""
_KNEE_REACH: dict[Robot, np.ndarray] = {}


def knee_reach_m(robot: Robot) -> np.ndarray:
    """(L,) m: per leg the largest distance from its second-to-last joint's origin to its
    foot frame over the last joint's range (the leg at full extension: a knee's proximal
    joint to the foot, as ATHLETE's thigh + shank from the hip pitch). That distance depends
    on the last joint's angle alone, which is sampled over its limits (cut to [-pi, pi])
    (KNEE_SAMPLES) at the identity base pose."""
    got = _KNEE_REACH.get(robot)
    if got is not None:
        return got
    n, n_legs = robot.joints_per_leg, robot.n_legs
    lo = np.maximum(robot.q_min_rad.reshape(n_legs, n)[:, -1], -np.pi)
    hi = np.minimum(robot.q_max_rad.reshape(n_legs, n)[:, -1], np.pi)
    u = np.linspace(0.0, 1.0, KNEE_SAMPLES)[:, None]
    q = np.zeros((KNEE_SAMPLES, n_legs, n))
    q[:, :, -1] = lo + u * (hi - lo)
    pose = np.tile([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], (KNEE_SAMPLES, 1))
    o = chunk_kernel(robot, pose, q.reshape(KNEE_SAMPLES, -1), False, False, True)
    dist = np.linalg.norm(o["foot"] - o["origins"][:, :, max(n - 2, 0)], axis=2)
    out = np.asarray(dist.max(axis=0))
    _KNEE_REACH[robot] = out
    return out


def chain_reach_m(robot: Robot, leg_index: int) -> float:
    """Upper bound of the distance (m) from 0-based leg ``leg_index``'s first joint to its
    foot frame: the sum of the link offsets after the first joint (for messages)."""
    links = np.linalg.norm(robot.placement_pos_m[leg_index, 1:], axis=1).sum()
    return float(links + np.linalg.norm(robot.foot_pos_m[leg_index]))


def numeric_leg_ik(robot: Robot, base_pose: np.ndarray, contact_world_m: np.ndarray,
                   leg_index: np.ndarray, q_ref_rad: np.ndarray,
                   q_init_rad: np.ndarray | None = None) -> np.ndarray:
    """Joint angles (M, K, n) rad within limits placing each instance's contact point at its
    target (M, K, 3) {W} m (arguments of :func:`solve_dls`, ``limits`` on).

    Raises UnreachableError naming the 1-based leg, its name and the first sample whose
    target the foot frame does not reach within REACH_TOL_M (1e-6 m) from the warm start and
    every restart seed: outside the workspace, or only reachable beyond a joint limit. A leg
    of n < 3 joints reaches only a surface: its least-squares residual is in the message.
    """
    contact = np.asarray(contact_world_m, dtype=float)
    if not np.all(np.isfinite(contact)):
        m_bad, k_bad = (int(v) for v in np.argwhere(~np.isfinite(contact))[0][:2])
        leg = int(np.asarray(leg_index)[k_bad]) + 1
        raise UnreachableError(f"leg {leg}: contact target of sample {m_bad} contains NaN or "
                               "inf")
    out = solve_dls(robot, base_pose, contact, leg_index, q_ref_rad, q_init_rad, limits=True)
    bad = out.residual_m > REACH_TOL_M
    if bad.any():
        i, k = (int(v) for v in np.argwhere(bad)[0])
        li = int(np.asarray(leg_index)[k])
        raise UnreachableError(_unreachable(robot, base_pose, contact, i, k, li,
                                            float(out.residual_m[i, k])))
    return out.q


def _unreachable(robot: Robot, base_pose: np.ndarray, contact: np.ndarray, i: int, k: int,
                 li: int, residual: float) -> str:
    """The message of instance k of sample i, leg li (0-based), left ``residual`` m away."""
    pose = check_base_pose(base_pose)
    pose_i = pose[min(i, len(pose) - 1)]
    first = chunk_kernel(robot, pose_i[None], np.zeros((1, robot.joints_per_leg)), False, False,
                         True, leg_index=np.array([li]))["origins"][0, 0, 0]
    foot = foot_targets(robot, contact[i, k])
    dist = float(np.linalg.norm(foot - first))
    why = (f"the foot frame stays {residual:.2e} m away (tolerance {REACH_TOL_M:g} m)")
    if robot.joints_per_leg < 3:
        why += f"; a {robot.joints_per_leg}-joint leg reaches only a surface"
    return (f"leg {li + 1} ({robot.leg_names[li]}): contact target "
            f"{np.round(contact[i, k], 4).tolist()} m (sample {i}) is unreachable within the "
            f"joint limits: {why}; first-joint-to-foot distance {dist:.4f} m, chain reach at "
            f"most {chain_reach_m(robot, li):.4f} m; move the footfall or the body")
