"""The tilt model of the ground-stiffness fit and its exact Jacobian (thesis §7.5.2; the
spring-mass balance of eqs. 2.5-2.6 with eq. 2.13's vertical springs; the model is derived in
:mod:`pipeline.estimate.stiffness`'s docstring).

In: per sample (or bin) s of S the IMU attitude of {R} in {W} as rotation matrices (S, 3, 3),
the contact points (S, L, 3) m and the centre of mass (S, 3) m in {R}, the footfall each foot
stands on (S, L) int (-1 in the air), the weight W (N). Out: the rotation (b, g) (S, 2) rad
the springs need away from the IMU attitude (:func:`tilt_residual`), and
:class:`TiltFit`: the whole least-squares problem over theta = (log(k_f / k_ref) (P,), G_f (P,)
m, the IMU's tilt mounting error e (2,) rad in {R}) with its residual vector and its
Jacobian in closed form (sparse: each bin depends on its planted footfalls and e only).

The balance per sample, M u = r with M = sum_l k_l phi_l phi_l^T, r = W e_1 - sum_l k_l a_l
phi_l, phi_l = [1, x_l, y_l], a_l = G_f(l) - v_z,l, gives u = (-p', b, g). Its derivatives
(M^-1 = N, psi_l = N phi_l):

- d u / d log k_f = -k_l psi_l (a_l + phi_l . u)   (l the foot on footfall f);
- d u / d G_f = -k_l psi_l;
- d u / d e_i = N sum_l k_l [dv_z,l phi_l - (a_l + phi_l . u) dphi_l - (dphi_l . u) phi_l]
  with dphi_l = [0, dx_l, dy_l] and (dx, dy, dv_z) from d v / d e_i = R (e_i x c) (the
  mounting error turns the body-frame points c by e x c: exact, the model is linear in e).

The priors (log k_f / ``PRIOR_LOG_SIGMA``, e / ``PRIOR_MOUNT_RAD``) and the gauge (the mean
G_f held at the tracker's within ``GAUGE_M``) are residuals too, so the solver sees one
vector. The analytic Jacobian replaces scipy's finite differences: on a 1-hour walk these took
about a hundred residual evaluations per iteration, 85 % of the estimate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.spatial.transform import Rotation

PRIOR_LOG_SIGMA = 1.0
"""A weak prior on log(k_f / k_ref) (a factor e either way) keeps a footfall whose load never
changes from running off; its sigma then stays near the prior and it is ``unknown``."""
GAUGE_M = 1e-4
"""The mean of the fitted ground heights is held at the tracker's mean within this, m."""
PRIOR_MOUNT_RAD = 0.05
"""A weak prior (about 3 deg) on the IMU's tilt mounting error fitted with the springs."""
SPARSE_PARAMS = 200
"""Above this many parameters the Jacobian is handed to the solver as a sparse matrix."""


def contact_geometry(quat_xyzw: np.ndarray, centres_body_m: np.ndarray, com_body_m: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Levers x, y (M, L) m from the centre of mass and the wheel-centre heights v_z (M, L)
    m relative to the body origin, world axes, under the IMU attitudes (M, 4)."""
    return levers(Rotation.from_quat(quat_xyzw).as_matrix(), centres_body_m, com_body_m)


def levers(rot: np.ndarray, centres_body_m: np.ndarray, com_body_m: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`contact_geometry` under attitudes given as rotation matrices (M, 3, 3)."""
    v = rot @ centres_body_m.transpose(0, 2, 1)  # (M, 3, L)
    com = (rot @ com_body_m[:, :, None])[..., 0]
    return v[:, 0] - com[:, None, 0], v[:, 1] - com[:, None, 1], v[:, 2]


@dataclass(frozen=True)
class _Balance:
    """The balance of M samples solved: k_l (M, L) N/m (0 in the air), a_l (M, L) m, phi
    (M, L, 3), N = M^-1 (M, 3, 3), u (M, 3)."""

    k: np.ndarray
    a: np.ndarray
    phi: np.ndarray
    inv: np.ndarray
    u: np.ndarray


def _balance(k_n_m: np.ndarray, g_m: np.ndarray, idx: np.ndarray, x: np.ndarray,
             y: np.ndarray, vz: np.ndarray, weight_n: float) -> _Balance:
    on = idx >= 0
    safe = np.where(on, idx, 0)
    k = np.where(on, k_n_m[safe], 0.0)
    a = np.where(on, g_m[safe] - vz, 0.0)
    phi = np.stack([np.ones_like(x), x, y], axis=-1)
    kphi = k[..., None] * phi
    mat = np.einsum("mli,mlj->mij", kphi, phi)
    rhs = -(kphi * a[..., None]).sum(axis=1)
    rhs[:, 0] += weight_n
    inv = np.linalg.inv(mat)
    u = (inv @ rhs[..., None])[..., 0]
    return _Balance(k, a, phi, inv, u)


def tilt_residual(k_n_m: np.ndarray, g_m: np.ndarray, idx: np.ndarray, x: np.ndarray,
                  y: np.ndarray, vz: np.ndarray, weight_n: float) -> np.ndarray:
    """(M, 2) rad: the rotation (b, g) (module docstring) the springs ``k_n_m`` (F,) on the
    grounds ``g_m`` (F,) need away from the IMU attitude at each of M samples; ``idx``
    (M, L) footfall of each foot (-1 in the air), levers x, y and contact-point heights vz
    (M, L) m."""
    return _balance(k_n_m, g_m, idx, x, y, vz, weight_n).u[:, 1:]


def _cross(e: np.ndarray, c: np.ndarray) -> np.ndarray:
    """e x c for e (3,) and c (..., 3)."""
    return np.cross(np.broadcast_to(e, c.shape), c)


@dataclass(frozen=True)
class TiltFit:
    """The fit's least-squares problem over S bins and P footfalls (module docstring).

    ``rot`` (S, 3, 3) the bins' mean IMU attitudes, ``contact_body_m`` (S, L, 3) m and
    ``com_body_m`` (S, 3) m their mean contact points and centre of mass in {R}, ``idx``
    (S, L) each foot's footfall 0..P-1 (-1 in the air), ``k_ref_n_m`` (P,) N/m,
    ``sigma_rad`` (S,) each bin's tilt noise, ``weight_n`` N, ``gauge_m`` the tracker's mean
    ground height, m. Residuals: 2 per bin (b, g over sigma, row 2 s + c), then P priors,
    the gauge and the 2 mounting priors."""

    rot: np.ndarray
    contact_body_m: np.ndarray
    com_body_m: np.ndarray
    idx: np.ndarray
    k_ref_n_m: np.ndarray
    sigma_rad: np.ndarray
    weight_n: float
    gauge_m: float

    @property
    def n_params(self) -> int:
        return 2 * len(self.k_ref_n_m) + 2

    def _solved(self, theta: np.ndarray) -> tuple[_Balance, np.ndarray]:
        """The balance at ``theta`` and the ground heights G_f (P,) m."""
        n_p = len(self.k_ref_n_m)
        eps = np.array([theta[-2], theta[-1], 0.0])
        c = self.contact_body_m + _cross(eps, self.contact_body_m)
        m = self.com_body_m + _cross(eps, self.com_body_m)
        bal = _balance(self.k_ref_n_m * np.exp(theta[:n_p]), theta[n_p:2 * n_p], self.idx,
                       *levers(self.rot, c, m), self.weight_n)
        return bal, theta[n_p:2 * n_p]

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        """(2 S + P + 3,) the weighted residual vector at ``theta`` (2 P + 2,)."""
        n_p = len(self.k_ref_n_m)
        bal, g = self._solved(theta)
        res = bal.u[:, 1:] / self.sigma_rad[:, None]
        return np.concatenate([res.ravel(), theta[:n_p] / PRIOR_LOG_SIGMA,
                               [(g.mean() - self.gauge_m) / GAUGE_M],
                               theta[-2:] / PRIOR_MOUNT_RAD])

    def jacobian(self, theta: np.ndarray) -> csr_matrix | np.ndarray:
        """d residuals / d theta in closed form (module docstring): a CSR matrix when the
        problem has more than ``SPARSE_PARAMS`` parameters, else a dense array."""
        n_p = len(self.k_ref_n_m)
        n_s, n_l = self.idx.shape
        bal, _ = self._solved(theta)
        psi = (bal.inv[:, None] @ bal.phi[..., None])[..., 0]  # (S, L, 3)
        pu = np.einsum("sli,si->sl", bal.phi, bal.u)
        scale = 1.0 / self.sigma_rad[:, None, None]
        d_logk = -(bal.k * (bal.a + pu))[..., None] * psi[..., 1:] * scale  # (S, L, 2)
        d_g = -bal.k[..., None] * psi[..., 1:] * scale
        d_eps = np.empty((n_s, 2, 2))
        for i in range(2):
            e_i = np.eye(3)[i]
            dv = (self.rot @ _cross(e_i, self.contact_body_m).transpose(0, 2, 1))  # (S, 3, L)
            dm = (self.rot @ _cross(e_i, self.com_body_m)[:, :, None])[..., 0]
            dphi = np.stack([np.zeros((n_s, n_l)), dv[:, 0] - dm[:, None, 0],
                             dv[:, 1] - dm[:, None, 1]], axis=-1)
            dvz = dv[:, 2]
            dpu = np.einsum("sli,si->sl", dphi, bal.u)
            term = bal.k[..., None] * (dvz[..., None] * bal.phi
                                       - (bal.a + pu)[..., None] * dphi
                                       - dpu[..., None] * bal.phi)
            d_eps[:, :, i] = (bal.inv @ term.sum(axis=1)[..., None])[:, 1:, 0]
        d_eps /= self.sigma_rad[:, None, None]
        on = self.idx >= 0
        s_i, l_i = np.nonzero(on)
        f_i = self.idx[s_i, l_i]
        rows_b = (2 * s_i[:, None] + np.arange(2)).ravel()  # (b, g) of each planted foot
        rows = [rows_b, rows_b, np.repeat(np.arange(2 * n_s), 2),
                2 * n_s + np.arange(n_p), np.full(n_p, 2 * n_s + n_p),
                2 * n_s + n_p + 1 + np.arange(2)]
        cols = [np.repeat(f_i, 2), np.repeat(n_p + f_i, 2),
                np.tile(2 * n_p + np.arange(2), 2 * n_s),
                np.arange(n_p), n_p + np.arange(n_p), 2 * n_p + np.arange(2)]
        vals = [d_logk[s_i, l_i].ravel(), d_g[s_i, l_i].ravel(), d_eps.ravel(),
                np.full(n_p, 1.0 / PRIOR_LOG_SIGMA), np.full(n_p, 1.0 / (n_p * GAUGE_M)),
                np.full(2, 1.0 / PRIOR_MOUNT_RAD)]
        jac = csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(2 * n_s + n_p + 3, self.n_params))
        return jac if self.n_params > SPARSE_PARAMS else jac.toarray()
