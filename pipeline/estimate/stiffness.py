"""Ground stiffness learned while walking: each footfall's vertical spring from how the body
settles as the load moves between the feet (thesis §7.5.2; the spring-mass model of §2.2.2).

In: the joint-state times t (N,) s; the IMU attitude of {R} in {W} (N, 4) x y z w (mounting
applied, NaN where there is none); the wheel centres (N, L, 3) m and the centre of mass
(N, 3) m in {R} (the kinematics at the identity pose) and the pre-sag vertical in {R}
(N, 3) (the support plane's normal); the
:class:`~pipeline.estimate.ground.Ground` of the footfall tracker (each footfall's stance
samples and ground height); the samples inside a lift or a plant move (N,) bool; the weight
W (N), the tire radius r (m); the springs the estimate used and its vertical loads (N, L) N.
Out: :class:`Stiffness`: per footfall of ``Ground.footfalls`` its effective vertical
stiffness k_f (tire and ground in series, N/m) with its 1-sigma, the reference it is judged
against and the verdict ``normal`` / ``soft`` / ``hard`` / ``unknown``; the warnings.

Why the IMU: the joints are rigid (brakes), so a tire compressing does not move any encoder;
only the body's attitude shows the sag. The observation is the body tilt the IMU measures,
the model the spring-mass balance of eqs. 2.5-2.6 with eq. 2.13's vertical springs, and the
unknowns every footfall's stiffness k_f and ground height G_f, fitted jointly over the walk.

Model, per sample n (small sag angles). Let v_l = R_imu (c_l - r n) be foot l's contact
point relative to the body origin in world axes (c_l its wheel centre, n the pre-sag vertical
in {R}: the support plane's normal; the tire bottom moves rigidly with the body as it sags,
eq. 2.2), m = R_imu c_com, x_l, y_l the horizontal levers v_l - m.
A small rotation (w_x, w_y) of the body away from the IMU attitude and a height p change the
contact heights by p + w_x v_y,l - w_y v_x,l. The tire compression of a foot planted on
footfall f (eq. 2.13, z up) is delta_l = G_f - v_z,l - p' + b x_l + g y_l with
b = w_y, g = -w_x and p' = p + w_x m_y - w_y m_x; its load F_l = k_f delta_l. Balance about
the centre of mass (eqs. 2.5-2.6; the tangential springs add no moment on a support whose
contacts share one height: the sag rotation moves them alike and the body's horizontal sag
cancels it):

    sum_l F_l [1, x_l, y_l] = [W, 0, 0]

is three linear equations in (-p', b, g) per sample: M u = [W, 0, 0] - sum_l k_f a_l [1, x_l,
y_l] with M = sum_l k_f [1, x_l, y_l]^T [1, x_l, y_l] and a_l = G_f - v_z,l. The
residual of the walk is (b, g): the rotation the springs would need away from what the IMU
saw. Where the body's load moves (a foot lifts, one is set down, the body shifts) that
rotation depends on every k_f (scale all k by s and the sag tilt from the weight scales by
1/s), while the G_f only set each footfall's preload; so k and G are told apart by the load
changing during the stance. The residuals are taken on bins of ``BIN_S`` (samples closer than
the encoder smoothing are not independent; a bin is split where a foot lands or lifts), the
model evaluated on each bin's mean geometry, and minimised over (log k_f, G_f) by
``scipy.optimize.least_squares`` with the exact sparse Jacobian of
:class:`pipeline.estimate.tilt_model.TiltFit` (k_f = k_ref exp(lambda_f) stays positive;
trust-region steps solved exactly on the dense Jacobian of a window's ~100 parameters, by LSMR
on the sparse one of a longer walk), starting at the reference springs and the tracker's
heights; the mean of the G_f is held at the tracker's (a common height offset is the body
height p', not seen). The IMU's tilt mounting error e (2 angles in {R}) is fitted with them:
the estimate measures the mounting against the sag its assumed springs predict, so on soft
ground it is off by mrad, and a tilt error shifts every lever by e H (H the centre of mass
height: 9 mm at 6 mrad on ATHLETE), which the grounds cannot absorb (a constant tilt offset
they can: it is a ground slope). The contact points hang below the wheel centres along the
pre-sag vertical: first the support plane's, then (a second pass started from the first) the
normal of the planted wheel centres lowered by the fitted G_f (the tracker's heights carry the
sag of the feet they were measured against; a tilt error e of that vertical moves every lever
by r e).

Assumptions: linear springs per footfall around its load (G_f absorbs the preload: for a
two-stage tire k_f is the tangent stiffness at the footfall's load, and the reference is
the tangent of the springs there); the compliance sits at the contacts (thesis §2.2.2; a
flexing structure lumps into k); quasi-static walking; the IMU's tilt error is white: each
bin's residual is weighted by the IMU's own tilt noise (:func:`imu_tilt_noise`, from its
second differences) over the root of its sample count, and the 1-sigma is the fit's
covariance scaled up by chi^2 / dof when the residuals scatter more (the log's own noise,
nothing from a simulator); weak priors (``tilt_model.PRIOR_LOG_SIGMA``,
``PRIOR_MOUNT_RAD``) keep the unobservable directions from running off. Samples used: an
IMU attitude, at least three feet in a stance, every other foot in its swing (lifts and
plants carry partial loads, eq. 2.10, and are left out), every angle known.

Verdict: ``soft`` / ``hard`` when |k_f - k_ref| > ``K_SIGMA`` sigma_f (below / above); else
``normal``. ``unknown`` (k_f NaN) when the footfall has no usable sample or its load never
changed enough to learn k from: K_SIGMA sigma_f > ``MAX_REL_SIGMA`` k_ref (even ground half
as stiff would not be told). k_ref is the leg's k_zz of the springs the estimate used (the
calibration's, the given file's or the default: the caller says which).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from pipeline.estimate.container import EstimatedFootfall
from pipeline.estimate.ground import Ground, flattened
from pipeline.estimate.support import fit_plane
from pipeline.estimate.tilt_model import SPARSE_PARAMS, TiltFit
from pipeline.statics.sag import compression_m
from pipeline.statics.springs import Springs

BIN_S = 0.25
"""Residuals are averaged over bins of this length, s (the encoder smoothing window)."""
K_SIGMA = 3.0
"""A footfall is soft or hard ground when its k differs from the reference by this many sigma."""
MAX_REL_SIGMA = 0.5
"""k is reported only when K_SIGMA sigma <= this fraction of the reference (else unknown)."""
MIN_BINS = 8
"""Fewer usable bins than this: nothing is fitted (the walk is too short)."""
GROUND_KINDS = ("normal", "soft", "hard", "unknown")
MAX_NFEV = 200


@dataclass(frozen=True)
class Stiffness:
    """Per footfall of ``Ground.footfalls`` (F,): k_zz_n_m and k_zz_sigma_n_m (N/m, NaN when
    unknown), k_ref_n_m (N/m), ground (``GROUND_KINDS``); samples_used, bins_used;
    residual_sigma_rad (the scatter of a bin's tilt residual, rad; NaN when not fitted);
    warnings."""

    k_zz_n_m: np.ndarray
    k_zz_sigma_n_m: np.ndarray
    k_ref_n_m: np.ndarray
    ground: tuple[str, ...]
    samples_used: int
    bins_used: int
    residual_sigma_rad: float
    warnings: tuple[str, ...]


def not_learned(ground: Ground, springs: Springs) -> Stiffness:
    """The :class:`Stiffness` of footfalls whose stiffness was not fitted: k and sigma NaN,
    ground ``unknown``, the reference k_zz of each foot's springs."""
    f_count = len(ground.footfalls)
    k_ref = np.array([float(springs.k_zz_n_per_m[f.leg - 1]) for f in ground.footfalls])
    return Stiffness(np.full(f_count, np.nan), np.full(f_count, np.nan), k_ref,
                     ("unknown",) * f_count, 0, 0, float("nan"), ())


def stance_index(ground: Ground, n: int) -> np.ndarray:
    """(N, L) int: index into ``ground.footfalls`` of the stance each foot is in (-1: none)."""
    out = np.full((n, ground.off.shape[1]), -1, dtype=int)
    for i, f in enumerate(ground.footfalls):
        out[f.start:f.end + 1, f.leg - 1] = i
    return out


def presag_up(centres_body_m: np.ndarray, idx: np.ndarray, g_m: np.ndarray,
              up_body: np.ndarray) -> np.ndarray:
    """(M, 3) the pre-sag vertical in {R}: the normal of the plane of the planted wheel
    centres (M, L, 3) lowered by their footfalls' ground heights ``g_m`` (F,) along the
    previous vertical ``up_body`` (M, 3) (:func:`pipeline.estimate.ground.flattened`);
    ``idx`` (M, L) each foot's footfall (-1 in the air). Rows with fewer than three planted
    feet keep ``up_body``."""
    on = idx >= 0
    lowered = flattened(centres_body_m, np.where(on, g_m[np.where(on, idx, 0)], 0.0), up_body)
    coef, ok = fit_plane(lowered, on)
    normal = np.stack([-coef[:, 0], -coef[:, 1], np.ones(len(coef))], axis=1)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    return np.where(ok[:, None], normal, up_body)


def usable_samples(quat_xyzw: np.ndarray, idx: np.ndarray, transitions: np.ndarray,
                   resolvable: np.ndarray) -> np.ndarray:
    """(N,) bool: samples the fit uses (module docstring)."""
    have = np.isfinite(quat_xyzw).all(axis=1)
    return np.asarray(have & ((idx >= 0).sum(axis=1) >= 3) & ~transitions
                      & resolvable.all(axis=1))


def reference_stiffness(ground: Ground, springs: Springs, loads_n: np.ndarray) -> np.ndarray:
    """(F,) N/m: each footfall's leg k_zz at its median estimated load (the tangent of a
    two-stage tire there; its k_zz for a linear one)."""
    out = np.empty(len(ground.footfalls))
    for i, f in enumerate(ground.footfalls):
        load = loads_n[f.start:f.end + 1, f.leg - 1]
        fz = float(np.nanmedian(load)) if np.isfinite(load).any() else 0.0
        comp = compression_m(np.full(springs.n_legs, max(fz, 0.0)), springs)
        _, k_t = springs.vertical_force(np.maximum(comp, 1e-9))
        out[i] = float(k_t[f.leg - 1])
    return out


def imu_tilt_noise(quat_xyzw: np.ndarray) -> float:
    """One IMU sample's tilt noise, rad: 1.4826 median |second difference| / sqrt(6) of the
    attitude's world x and y tilt (as :mod:`pipeline.estimate.noise` measures the encoders:
    the second differences of a slowly moving attitude are its white noise)."""
    up = Rotation.from_quat(quat_xyzw).apply([0.0, 0.0, 1.0])
    if len(up) < 3:
        return float("nan")
    d2 = np.abs(np.diff(up[:, :2], n=2, axis=0))
    return float(max(1.4826 * np.median(d2) / np.sqrt(6.0), 1e-7))


def _bins(t_s: np.ndarray) -> np.ndarray:
    """(M,) bin number of each used sample: runs of BIN_S, a new bin at every gap."""
    rel = t_s - t_s[0]
    raw = np.floor(rel / BIN_S).astype(int)
    return np.concatenate([[0], np.cumsum(np.diff(raw) != 0)])


def _verdicts(k: np.ndarray, sig: np.ndarray, ref: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    known = np.isfinite(k) & np.isfinite(sig) & (K_SIGMA * sig <= MAX_REL_SIGMA * ref)
    k_out = np.where(known, k, np.nan)
    s_out = np.where(known, sig, np.nan)
    kinds = []
    for i in range(len(k)):
        if not known[i]:
            kinds.append("unknown")
        elif k[i] < ref[i] - K_SIGMA * sig[i]:
            kinds.append("soft")
        elif k[i] > ref[i] + K_SIGMA * sig[i]:
            kinds.append("hard")
        else:
            kinds.append("normal")
    return k_out, s_out, tuple(kinds)


def _not_learned(ground: Ground, ref: np.ndarray, used: int, bins: int, why: str
                 ) -> Stiffness:
    n_f = len(ground.footfalls)
    return Stiffness(np.full(n_f, np.nan), np.full(n_f, np.nan), ref, ("unknown",) * n_f,
                     used, bins, float("nan"), (why,))


def footfall_stiffness(t_s: np.ndarray, quat_xyzw: np.ndarray, centres_body_m: np.ndarray,
                       up_body: np.ndarray, com_body_m: np.ndarray, ground: Ground,
                       transitions: np.ndarray,
                       resolvable: np.ndarray, weight_n: float, radius_m: float,
                       springs: Springs, loads_n: np.ndarray, springs_source: str
                       ) -> Stiffness:
    """Every footfall's stiffness with its sigma and verdict (module docstring)."""
    n = len(t_s)
    idx_all = stance_index(ground, n)
    ref = reference_stiffness(ground, springs, loads_n)
    use = usable_samples(quat_xyzw, idx_all, transitions, resolvable)
    short = ("the walk is too short to learn the ground stiffness from: {}; footfalls' "
             "k_zz are left empty (ground unknown)")
    if not use.any():
        return _not_learned(ground, ref, 0, 0, short.format(
            "no sample has an IMU attitude with three feet planted and none being lifted or "
            "set down"))
    rows = np.flatnonzero(use)
    bins = _bins(t_s[rows])
    n_bins = int(bins[-1]) + 1
    if n_bins < MIN_BINS:
        return _not_learned(ground, ref, rows.size, n_bins, short.format(
            f"{rows.size * 1.0 / max(n, 1):.0%} of its samples are usable, "
            f"{n_bins * BIN_S:.1f} s"))
    idx = idx_all[rows]
    up = up_body[rows] / np.linalg.norm(up_body[rows], axis=1, keepdims=True)
    present = np.unique(idx[idx >= 0])
    n_p = present.size
    local = np.full(len(ground.footfalls), -1)
    local[present] = np.arange(n_p)
    idx_l = np.where(idx >= 0, local[np.where(idx >= 0, idx, 0)], -1)
    # the model is evaluated on the mean geometry of each piece of a bin with one set of
    # planted footfalls (the body moves slowly: second-order in the motion within a bin)
    starts = np.flatnonzero(np.r_[True, (np.diff(bins) != 0)
                                  | (np.diff(idx_l, axis=0) != 0).any(axis=1)])
    cnt = np.diff(np.r_[starts, rows.size]).astype(float)

    def mean(a: np.ndarray) -> np.ndarray:
        return np.add.reduceat(a, starts, axis=0) / cnt.reshape(-1, *([1] * (a.ndim - 1)))

    rot = mean(Rotation.from_quat(quat_xyzw[rows]).as_matrix())
    com_b = mean(com_body_m[rows])
    contact_b = mean(centres_body_m[rows] - radius_m * up[:, None, :])
    idx_s = idx_l[starts]
    n_s = starts.size
    k_ref = ref[present]
    g0 = np.array([ground.footfalls[i].ground_z_m for i in present])
    sigma_s = imu_tilt_noise(quat_xyzw[rows]) / np.sqrt(cnt)
    fit = TiltFit(rot, contact_b, com_b, idx_s, k_ref, sigma_s, weight_n, float(g0.mean()))
    theta0 = np.concatenate([np.zeros(n_p), g0, np.zeros(2)])
    solver = "lsmr" if fit.n_params > SPARSE_PARAMS else "exact"
    sol = least_squares(fit.residuals, theta0, jac=fit.jacobian, x_scale="jac",
                        method="trf", tr_solver=solver, max_nfev=MAX_NFEV)
    # second pass: the pre-sag vertical from the fitted grounds (the tracker's heights carry
    # the sag of the feet they were measured against), the fit started where the first ended
    up = presag_up(centres_body_m[rows], idx_l, sol.x[n_p:2 * n_p], up)
    fit = replace(fit, contact_body_m=mean(centres_body_m[rows] - radius_m * up[:, None, :]))
    sol = least_squares(fit.residuals, sol.x, jac=fit.jacobian, x_scale="jac",
                        method="trf", tr_solver=solver, max_nfev=MAX_NFEV)
    jac = sol.jac.toarray() if hasattr(sol.jac, "toarray") else np.asarray(sol.jac)
    dof = max(2 * n_s - 2 * n_p - 1, 1)
    s2 = max(1.0, float(np.sum(sol.fun[:2 * n_s] ** 2)) / dof)
    try:
        cov = np.linalg.pinv(jac.T @ jac) * s2
        sig_l = np.sqrt(np.clip(np.diag(cov)[:n_p], 0.0, None))
    except np.linalg.LinAlgError:
        sig_l = np.full(n_p, np.inf)
    k_fit = k_ref * np.exp(sol.x[:n_p])
    k_all = np.full(len(ground.footfalls), np.nan)
    s_all = np.full(len(ground.footfalls), np.nan)
    k_all[present] = k_fit
    s_all[present] = k_fit * sig_l
    k_out, s_out, kinds = _verdicts(k_all, s_all, ref)
    warnings = []
    if not np.isfinite(k_out).any():
        warnings.append(short.format("no footfall's load changed enough during its stance"))
    elif springs_source.startswith("default"):
        warnings.append(f"ground stiffness is judged against the {springs_source} springs "
                        "(no calibration or springs file given): a tire that differs from "
                        "them shows as soft or hard ground")
    return Stiffness(k_out, s_out, ref, kinds, int(rows.size), n_bins, float(np.sqrt(s2)),
                     tuple(warnings))


def with_stiffness(records: tuple[EstimatedFootfall, ...], ground: Ground, stiff: Stiffness,
                   t_s: np.ndarray, contacts_world_m: np.ndarray
                   ) -> tuple[EstimatedFootfall, ...]:
    """The footfall records with their place (x, y of the tire bottom before sag at
    touchdown, ``contacts_world_m`` (N, L, 3) m {W}), stiffness and verdict: each record is
    the ``ground`` footfall of its leg that starts at its ``t_down``."""
    where = {(f.leg, float(t_s[f.start])): i for i, f in enumerate(ground.footfalls)
             if f.start < len(t_s)}
    out = []
    for r in records:
        i = where.get((r.leg, r.t_down))
        if i is None:
            out.append(r)
            continue
        f = ground.footfalls[i]
        xy = contacts_world_m[f.start, f.leg - 1, :2]
        out.append(replace(r, x_m=float(xy[0]), y_m=float(xy[1]),
                           k_zz=float(stiff.k_zz_n_m[i]),
                           k_zz_sigma=float(stiff.k_zz_sigma_n_m[i]), ground=stiff.ground[i]))
    return tuple(out)
