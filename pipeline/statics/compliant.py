"""The spring-mass compliant contact model, thesis section 2.2.2 (eqs. 2.1-2.14), batched.

In: contact points before sag p_i (N, L, 3) m and centre of mass c (N, 3) m in {W}, weight
(N,) or scalar N, :class:`~pipeline.statics.springs.Springs`, and the lift height of every
foot before sag h_i (N, L) m (thesis eq. 2.10's Delta h: 0 for a planted foot, > 0 for a
foot being lifted or set down, ``inf`` for a foot in the air).
Out: :class:`CompliantResult` -- forces (N, L, 3) N in {W}, sag, contact flags, residuals.

The robot is rigid and all compliance sits in the tires (the thesis' assumption). Instead of
the thesis' foot-displacement unknowns with distance constraints (eqs. 2.7-2.9), which only
enforce that rigidity, the unknowns here are the body's rigid displacement about its centre
of mass: translation d (3) and rotation R, so every foot moves by
Delta r_i = d + (R - I)(p_i - c) and the rigidity constraints hold by construction.
Forces (eqs. 2.11-2.13 in z-up {W}; delta_i = -(Delta r_i,z + h_i) is the tire compression):
    f_x = -k_xx Delta r_x,  f_y = -k_yy Delta r_y,  f_z = k_zz delta_i   if delta_i > 0
    f = 0 otherwise (eq. 2.14: the foot is not in contact; a foot never pulls).
(The tangential springs ramp up over the first millimetre of compression; see
:func:`foot_forces` for why.)
Balance (eqs. 2.5-2.6) about the displaced CoM: sum f_i + m g = 0, sum R(p_i - c) x f_i = 0.
The six equations are solved by a damped Newton iteration with exact residuals, vectorised
over all samples, with the contact set (and the Tweel stage) updated every iteration. A
partly lifted foot (0 < h_i < its loaded compression) carries a partial load: the lift/plant
transition of eqs. 2.10-2.14.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.errors import InputValueError, StaticsError
from pipeline.robot.rotations import rotation_matrices_about
from pipeline.statics.pseudoinverse import MIN_LOADED_FEET
from pipeline.statics.springs import Springs

TOL_REL = 1e-9
"""Convergence: |force residual| and |moment residual| / 1 m below TOL_REL x weight."""
MAX_ITER = 60
CHUNK = 2048
"""Samples per Newton batch: small enough to stay in cache (measured fastest on 2 cores)."""
TANGENTIAL_RAMP_M = 1e-3
"""Compression over which a tire's tangential springs reach full strength (see foot_forces)."""
MAX_ROTATION_RAD = 0.35
"""A sag rotation beyond this means the robot tips over (no statically stable solution)."""


@dataclass(frozen=True)
class CompliantResult:
    """Solution of N samples (L feet).

    forces_world_n : (N, L, 3) ground reaction on each foot, {W}, N.
    sag_translation_m : (N, 3) displacement d of the centre of mass, {W}, m.
    sag_rotvec_rad : (N, 3) rotation of the body about its CoM, rotation vector in {W}, rad.
    contact_after_m : (N, L, 3) contact points after sag, {W}, m.
    compression_m : (N, L) tire compression delta (negative: clearance above ground), m.
    in_contact : (N, L) bool, feet bearing load.
    residual : (N, 6) force (N) and moment (N m) imbalance at the solution.
    iterations : (N,) Newton iterations used. converged : (N,) bool.
    """

    forces_world_n: np.ndarray
    sag_translation_m: np.ndarray
    sag_rotvec_rad: np.ndarray
    contact_after_m: np.ndarray
    compression_m: np.ndarray
    in_contact: np.ndarray
    residual: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray


def _check_inputs(p: np.ndarray, c: np.ndarray, springs: Springs,
                  lift: np.ndarray) -> None:
    if p.ndim != 3 or p.shape[2] != 3 or c.shape != (p.shape[0], 3):
        raise InputValueError(
            f"contact points must be (N, L, 3) and CoM (N, 3); got {p.shape} and {c.shape}"
        )
    if springs.n_legs != p.shape[1]:
        raise InputValueError(
            f"springs are given for {springs.n_legs} feet but the robot has {p.shape[1]}"
        )
    if not (np.isfinite(p).all() and np.isfinite(c).all()):
        raise InputValueError("contact points or centre of mass contain NaN or inf")
    if np.isnan(lift).any() or (lift < 0).any():
        raise InputValueError("lift heights must be >= 0 m (use inf for a foot in the air)")
    candidates = np.isfinite(lift).sum(axis=1)
    if (candidates < MIN_LOADED_FEET).any():
        i = int(np.flatnonzero(candidates < MIN_LOADED_FEET)[0])
        raise StaticsError(
            f"sample {i} has only {int(candidates[i])} feet that can touch the ground; "
            f"static balance needs at least {MIN_LOADED_FEET}"
        )


def _forces_components(drx: np.ndarray, dry: np.ndarray, drz: np.ndarray, lift: np.ndarray,
                       springs: Springs) -> tuple[np.ndarray, ...]:
    """Eqs. 2.11-2.14 on (..., L) component arrays: fx, fy, fz, compression, ax, ay, az, bx,
    by (the nonzero entries of d f / d dr: ax = d fx/d dx, ay = d fy/d dy, az = d fz/d dz,
    bx = d fx/d dz, by = d fy/d dz), touching."""
    compression = -(drz + lift)
    fz, kz = springs.vertical_force(compression)
    touching = compression > 0
    ramp = np.clip(compression * (1.0 / TANGENTIAL_RAMP_M), 0.0, 1.0)
    d_ramp = (touching & (compression < TANGENTIAL_RAMP_M)) * (1.0 / TANGENTIAL_RAMP_M)
    kx, ky = springs.k_xx_n_per_m, springs.k_yy_n_per_m
    ax, ay = -kx * ramp, -ky * ramp
    fx, fy = ax * drx, ay * dry
    bx, by = kx * drx * d_ramp, ky * dry * d_ramp  # compression falls as dz rises
    return fx, fy, fz, compression, ax, ay, -kz, bx, by, touching


def foot_forces(dr: np.ndarray, lift: np.ndarray, springs: Springs
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forces of eqs. 2.11-2.14 from foot displacements.

    ``dr`` (..., L, 3) m: displacement of each contact point by sag; ``lift`` (..., L) m.
    Returns forces (..., L, 3) N, compression (..., L) m and the contact flags (..., L).
    The tangential springs are scaled by s = min(1, compression / TANGENTIAL_RAMP_M): a tire
    that is barely touching can hold only a small tangential force (its friction capacity
    vanishes with its load). Without this 1 mm ramp the tangential forces would jump at
    lift-off and the balance equations would have no solution at the instant of release.
    """
    fx, fy, fz, compression, *_, touching = _forces_components(
        dr[..., 0], dr[..., 1], dr[..., 2], lift, springs)
    return np.stack([fx, fy, fz], axis=-1), compression, touching


def _state(d: np.ndarray, rot: np.ndarray, rho0: np.ndarray, lift: np.ndarray,
           springs: Springs, w: np.ndarray, want_jac: bool = True
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray, np.ndarray,
                      np.ndarray]:
    """State at displacement (d (N, 3), rot (N, 3, 3)) with lever arms ``rho0`` (3, N, L)
    (component-major, contiguous per component, for speed). Returns forces (3, N, L),
    residual (N, 6), Jacobian (N, 6, 6) d res / d (d, dtheta) (left-multiplied rotation
    increment), compression (N, L), contact flags (N, L), rotated lever arms rho (3, N, L)."""
    x0, y0, z0 = rho0[0], rho0[1], rho0[2]
    r = rot[:, :, :, None]
    # rho = rot @ rho0 written out: batched 3x3 matmuls are slow for tiny matrices
    px = r[:, 0, 0] * x0 + r[:, 0, 1] * y0 + r[:, 0, 2] * z0
    py = r[:, 1, 0] * x0 + r[:, 1, 1] * y0 + r[:, 1, 2] * z0
    pz = r[:, 2, 0] * x0 + r[:, 2, 1] * y0 + r[:, 2, 2] * z0
    fx, fy, fz, compression, ax, ay, az, bx, by, touching = _forces_components(
        d[:, 0:1] + (px - x0), d[:, 1:2] + (py - y0), d[:, 2:3] + (pz - z0), lift, springs)
    one = np.ones(lift.shape[1])
    res = np.empty((len(d), 6))
    res[:, 0], res[:, 1], res[:, 2] = fx @ one, fy @ one, fz @ one - w
    res[:, 3] = (py * fz - pz * fy) @ one
    res[:, 4] = (pz * fx - px * fz) @ one
    res[:, 5] = (px * fy - py * fx) @ one
    f = np.stack([fx, fy, fz])
    rho = np.stack([px, py, pz])
    if not want_jac:
        return f, res, None, compression, touching, rho
    # released candidate feet get a tiny stiffness to keep the Jacobian regular
    eps = (1e-6 * springs.k_zz_n_per_m) * (np.isfinite(lift) & ~touching)
    ax, ay, az = ax - eps, ay - eps, az - eps
    # d f_i / d u = [D, -D [rho]x] with D = [[ax, 0, bx], [0, ay, by], [0, 0, az]] and the
    # moment rows rho_i x (d f_i / d u), expanded by hand into per-foot terms (N, 30, L)
    # summed over the feet in one reduction (tests check it against finite differences).
    xx, yy, zz, xy, xz, yz = px * px, py * py, pz * pz, px * py, px * pz, py * pz
    terms = (
        ax, ay, az, bx, by, bx * py, ax * pz - bx * px, ax * py, by * py - ay * pz, by * px,
        ay * px, az * py, az * px, ay * pz, py * az - pz * by, az * yy - by * yz + ay * zz,
        by * xz - az * xy, ay * xz, ax * pz, pz * bx - px * az, bx * yz - az * xy,
        ax * zz - bx * xz + az * xx, ax * yz, ax * py, ay * px, px * by - py * bx,
        by * xy - ay * xz - bx * yy, bx * xy - by * xx - ax * yz, ay * xx + ax * yy,
    )
    sm = np.empty((len(d), len(terms)))
    for k, term in enumerate(terms):
        sm[:, k] = term @ one
    jac = np.zeros((len(d), 6, 6))
    jac[:, 0, 0], jac[:, 0, 2], jac[:, 0, 3], jac[:, 0, 4], jac[:, 0, 5] = (
        sm[:, 0], sm[:, 3], sm[:, 5], sm[:, 6], -sm[:, 7])
    jac[:, 1, 1], jac[:, 1, 2], jac[:, 1, 3], jac[:, 1, 4], jac[:, 1, 5] = (
        sm[:, 1], sm[:, 4], sm[:, 8], -sm[:, 9], sm[:, 10])
    jac[:, 2, 2], jac[:, 2, 3], jac[:, 2, 4] = sm[:, 2], sm[:, 11], -sm[:, 12]
    jac[:, 3, 1], jac[:, 3, 2], jac[:, 3, 3], jac[:, 3, 4], jac[:, 3, 5] = (
        -sm[:, 13], sm[:, 14], sm[:, 15], sm[:, 16], -sm[:, 17])
    jac[:, 4, 0], jac[:, 4, 2], jac[:, 4, 3], jac[:, 4, 4], jac[:, 4, 5] = (
        sm[:, 18], sm[:, 19], sm[:, 20], sm[:, 21], -sm[:, 22])
    jac[:, 5, 0], jac[:, 5, 1], jac[:, 5, 2], jac[:, 5, 3], jac[:, 5, 4], jac[:, 5, 5] = (
        -sm[:, 23], sm[:, 24], sm[:, 25], sm[:, 26], sm[:, 27], sm[:, 28])
    # d rho / d theta terms: sum_i [f_i]x [rho_i]x = sum_i rho_i f_i^T - (f_i . rho_i) I
    outer = np.empty((len(d), 3, 3))
    for i, ri in enumerate((px, py, pz)):
        for j, fj in enumerate((fx, fy, fz)):
            outer[:, i, j] = (ri * fj) @ one
    jac[:, 3:, 3:] += outer
    tr = outer[:, 0, 0] + outer[:, 1, 1] + outer[:, 2, 2]
    for k in (3, 4, 5):
        jac[:, k, k] -= tr
    return f, res, jac, compression, touching, rho


def balance_residual_jacobian(d: np.ndarray, rot: np.ndarray, rho0: np.ndarray,
                              lift: np.ndarray, springs: Springs, weight_n: np.ndarray
                              ) -> tuple[np.ndarray, np.ndarray]:
    """The Newton kernel's balance residual (N, 6) (N and N m, eqs. 2.5-2.6) and its exact
    Jacobian (N, 6, 6) with respect to (d, a left-multiplied rotation increment), at body
    displacements ``d`` (N, 3) m and rotations ``rot`` (N, 3, 3); lever arms ``rho0``
    (3, N, L) m (component-major), lift heights (N, L) m, weights (N,) N."""
    _, res, jac, *_ = _state(d, rot, rho0, lift, springs, weight_n)
    assert jac is not None
    return res, jac


def increment_rotations(rotvec: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) of rotation vectors (N, 3) rad (Rodrigues)."""
    return _increment(rotvec)


def _increment(rotvec: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) of rotation vectors (N, 3) rad (Rodrigues)."""
    ang = np.linalg.norm(rotvec, axis=1)
    axis = np.where(ang[:, None] > 0, rotvec / np.maximum(ang, 1e-300)[:, None],
                    np.array([0.0, 0.0, 1.0]))
    return rotation_matrices_about(axis, ang)


def _compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a @ b for stacks of 3x3 matrices (N, 3, 3), written out (batched matmul of tiny
    matrices is an order of magnitude slower)."""
    out = np.empty_like(a)
    for i in range(3):
        for k in range(3):
            out[:, i, k] = (a[:, i, 0] * b[:, 0, k] + a[:, i, 1] * b[:, 1, k]
                            + a[:, i, 2] * b[:, 2, k])
    return out


def _rotation_angle(rot: np.ndarray) -> np.ndarray:
    """Rotation angles (N,) rad of rotation matrices (N, 3, 3)."""
    return np.arccos(np.clip((np.einsum("nii->n", rot) - 1.0) / 2.0, -1.0, 1.0))


def _solve_chunk(p: np.ndarray, c: np.ndarray, lift: np.ndarray, w: np.ndarray,
                 springs: Springs, tol_rel: float, max_iter: int) -> dict[str, np.ndarray]:
    """Damped Newton on one chunk of samples; inputs already validated."""
    n = len(p)
    rho0 = np.ascontiguousarray((p - c[:, None, :]).transpose(2, 0, 1))  # (3, n, L)
    lift_guess = np.where(np.isfinite(lift), lift, 0.0)
    k_sum = (springs.k_zz_n_per_m * (lift_guess == 0)).sum(axis=1)
    k_sum = np.where(k_sum > 0, k_sum, springs.k_zz_n_per_m.sum())
    d = np.zeros((n, 3))
    d[:, 2] = -w / k_sum
    rot = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    iters = np.zeros(n, dtype=int)
    done = np.zeros(n, dtype=bool)
    failed = np.zeros(n, dtype=bool)
    _, res, jac, _, touch, _ = _state(d, rot, rho0, lift, springs, w)
    assert jac is not None
    n_touch = touch.sum(axis=1)
    active = np.arange(n)
    for _ in range(max_iter):
        norm = np.abs(res[active]).max(axis=1)  # N and N m (moments per 1 m of lever)
        ok = (norm <= tol_rel * w[active]) & (n_touch[active] >= MIN_LOADED_FEET)
        done[active[ok]] = True
        act = active[~ok]
        if act.size == 0:
            break
        try:
            du = -np.linalg.solve(jac[act], res[act][..., None])[..., 0]
        except np.linalg.LinAlgError:
            du = -(np.linalg.pinv(jac[act]) @ res[act][..., None])[..., 0]
        # damped Newton: the full step (state and Jacobian evaluated there in one pass) unless
        # the residual's 2-norm grows; then halve that row's step up to 12 times
        base = np.linalg.norm(res[act], axis=1)
        d_new = d[act] + du[:, :3]
        rot_new = _compose(_increment(du[:, 3:]), rot[act])
        _, res_new, jac_new, _, touch_new, _ = _state(d_new, rot_new, rho0[:, act], lift[act],
                                                      springs, w[act])
        assert jac_new is not None
        grow = np.linalg.norm(res_new, axis=1) > base * (1 - 1e-4)
        if grow.any():
            rows = np.flatnonzero(grow)
            alpha = np.ones(rows.size)
            for _halving in range(12):
                alpha *= 0.5
                sub = act[rows]
                d_try = d[sub] + alpha[:, None] * du[rows, :3]
                rot_try = _compose(_increment(alpha[:, None] * du[rows, 3:]), rot[sub])
                _, res_try, _, _, _, _ = _state(d_try, rot_try, rho0[:, sub], lift[sub], springs,
                                                w[sub], want_jac=False)
                d_new[rows], rot_new[rows] = d_try, rot_try
                still = np.linalg.norm(res_try, axis=1) > base[rows] * (1 - 1e-4 * alpha)
                if not still.any():
                    break
                rows, alpha = rows[still], alpha[still]
            fix = np.flatnonzero(grow)
            sub = act[fix]
            _, r_fix, j_fix, _, t_fix, _ = _state(d_new[fix], rot_new[fix], rho0[:, sub],
                                                  lift[sub], springs, w[sub])
            assert j_fix is not None
            res_new[fix], jac_new[fix], touch_new[fix] = r_fix, j_fix, t_fix
        d[act], rot[act] = d_new, rot_new
        res[act], jac[act], n_touch[act] = res_new, jac_new, touch_new.sum(axis=1)
        iters[act] += 1
        tipped = _rotation_angle(rot_new) > MAX_ROTATION_RAD
        failed[act[tipped]] = True
        active = act[~tipped]
    failed |= ~done
    f, res, _, compression, touch, rho = _state(d, rot, rho0, lift, springs, w, want_jac=False)
    return {"f": f.transpose(1, 2, 0), "d": d, "rot": rot, "res": res,
            "compression": compression, "touch": touch, "rho": rho.transpose(1, 2, 0),
            "iters": iters, "failed": failed}


def solve_compliant(contact_world_m: np.ndarray, com_world_m: np.ndarray,
                    weight_n: float | np.ndarray, springs: Springs,
                    lift_m: np.ndarray | None = None, *, on_failure: str = "raise",
                    tol_rel: float = TOL_REL, max_iter: int = MAX_ITER,
                    chunk: int = CHUNK) -> CompliantResult:
    """Solve forces and sag together for N samples (see module docstring).

    ``lift_m`` (N, L) defaults to zeros (every foot planted). ``on_failure="raise"`` raises
    StaticsError naming the first sample with no stable solution (the robot tips, or fewer
    than three feet end up loaded); ``"flag"`` returns NaN forces on those samples with
    ``converged`` False (an explicit flag, never a silent NaN). Samples are solved in chunks
    of ``chunk`` (cache-sized; the result does not depend on it).
    """
    p = np.asarray(contact_world_m, dtype=float)
    c = np.asarray(com_world_m, dtype=float)
    n = p.shape[0] if p.ndim == 3 else 0
    lift = np.zeros(p.shape[:2]) if lift_m is None else np.array(
        np.broadcast_to(np.asarray(lift_m, dtype=float), p.shape[:2]))
    _check_inputs(p, c, springs, lift)
    if on_failure not in ("raise", "flag"):
        raise InputValueError(f"on_failure must be 'raise' or 'flag', got {on_failure!r}")
    w = np.array(np.broadcast_to(np.asarray(weight_n, dtype=float), (n,)))
    if not np.all(np.isfinite(w) & (w > 0)):
        raise InputValueError("weight must be finite and > 0 N")
    parts = [_solve_chunk(p[i:i + chunk], c[i:i + chunk], lift[i:i + chunk], w[i:i + chunk],
                          springs, tol_rel, max_iter) for i in range(0, n, chunk)]
    out = {k: np.concatenate([part[k] for part in parts]) for k in parts[0]}
    failed = out["failed"]
    if failed.any() and on_failure == "raise":
        i = int(np.flatnonzero(failed)[0])
        raise StaticsError(
            f"sample {i}: no statically stable spring-mass solution (the centre of mass is "
            f"outside the support of feet {np.flatnonzero(np.isfinite(lift[i])) + 1} or "
            f"the springs cannot hold it); check the pose and which feet are lifted"
        )
    d = out["d"]
    return CompliantResult(
        forces_world_n=np.where(failed[:, None, None], np.nan, out["f"]),
        sag_translation_m=d,
        sag_rotvec_rad=Rotation.from_matrix(out["rot"]).as_rotvec(),
        contact_after_m=c[:, None, :] + d[:, None, :] + out["rho"],
        compression_m=out["compression"],
        in_contact=out["touch"] & ~failed[:, None],
        residual=out["res"],
        iterations=out["iters"],
        converged=~failed,
    )


def apply_sag(base_pose: np.ndarray, com_world_m: np.ndarray, sag_translation_m: np.ndarray,
              sag_rotvec_rad: np.ndarray) -> np.ndarray:
    """Base poses (N, 7) after sag: {R} rotated about the CoM by the sag rotation, then
    translated with it. Inputs (N, 7), (N, 3), (N, 3), (N, 3) in {W}."""
    pose = np.atleast_2d(np.asarray(base_pose, dtype=float))
    rot = Rotation.from_rotvec(sag_rotvec_rad)
    out = np.empty((len(rot), 7))
    out[:, :3] = com_world_m + sag_translation_m + rot.apply(pose[:, :3] - com_world_m)
    out[:, 3:] = (rot * Rotation.from_quat(pose[:, 3:])).as_quat()
    return out
