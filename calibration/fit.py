"""Weighted nonlinear least squares of the spring-mass model against hold-averaged data.

In: a :class:`~calibration.model.CalibrationModel`, an :class:`Observations` set (hold means,
their standard errors, which entries to use) and a starting parameter vector theta0 (P,).
Out: a :class:`FitResult` -- the optimum, the weighted Jacobian there, the covariance of
theta, chi-square, rank, condition number and the directions the data cannot determine.

Residual of hold h, sensor s: r_hs = (m_hs(theta) - y_hs) / sem_hs (each weighted by its own
noise), minimised by :func:`scipy.optimize.least_squares` (trust-region reflective) with the
model's implicit-function Jacobian. At the optimum, with the weighted Jacobian J_w = U S V^T:
  Cov(theta) = V S^-2 V^T x max(1, chi2 / dof)        (Birge ratio: never claim better than
                                                       the residuals allow)
A direction v_i is *identified* when its standard deviation 1 / s_i (ln-stiffness units =
relative) stays below ``IDENT_SIGMA_MAX``; the others are named as combinations of the
parameters (``unidentified``). ``rank`` counts the identified directions; the condition number
is s_max / s_min of J_w.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from calibration.model import CalibrationModel, Prediction

IDENT_SIGMA_MAX = 0.10
"""A parameter direction with sigma (relative, ln k units) above this is not identified."""
FAILED_RESIDUAL = 1e3
"""Residual given to a hold whose spring-mass solution fails (the robot would tip)."""


@dataclass(frozen=True)
class Observations:
    """Hold-averaged measurements aligned with :meth:`Prediction.stacked`.

    y : (H, M) measured means. sem : (H, M) their standard errors. use : (H, M) bool.
    labels : (M,) sensor label of every column (``corner_3``, ``tire_1``, ``up_x``).
    """

    y: np.ndarray
    sem: np.ndarray
    use: np.ndarray
    labels: tuple[str, ...]

    @property
    def n_used(self) -> int:
        """Number of residuals."""
        return int(self.use.sum())

    def subset(self, holds: np.ndarray) -> Observations:
        """Observations of the holds ``holds`` (H',) (a subset or a resampling)."""
        return Observations(self.y[holds], self.sem[holds], self.use[holds], self.labels)


@dataclass(frozen=True)
class FitResult:
    """One fit. theta (P,); cov (P, P); jac_w (R, P) weighted Jacobian; residual_w (R,);
    chi2, dof; birge (>= 1) covariance scale; singular (P,) values of J_w; rank; condition;
    unidentified: names of the undetermined directions; converged; nfev; message."""

    theta: np.ndarray
    cov: np.ndarray
    jac_w: np.ndarray
    residual_w: np.ndarray
    chi2: float
    dof: int
    birge: float
    singular: np.ndarray
    rank: int
    condition: float
    unidentified: list[str] = field(default_factory=list)
    unidentified_params: list[str] = field(default_factory=list)
    converged: bool = True
    nfev: int = 0
    message: str = ""

    @property
    def sigma(self) -> np.ndarray:
        """(P,) 1-sigma of theta (ln units for stiffnesses: relative)."""
        return np.sqrt(np.clip(np.diag(self.cov), 0.0, None))

    @property
    def correlation(self) -> np.ndarray:
        """(P, P) correlation matrix of theta."""
        s = self.sigma
        with np.errstate(invalid="ignore", divide="ignore"):
            c = self.cov / np.outer(s, s)
        return np.where(np.isfinite(c), c, 0.0)


def residuals(model: CalibrationModel, obs: Observations, theta: np.ndarray,
              solved: Solved | None = None) -> np.ndarray:
    """Weighted residuals (R,) at ``theta``; failed holds get ``FAILED_RESIDUAL``."""
    pred = model.predict(theta) if solved is None else solved.at(theta)[0]
    r = (pred.stacked() - obs.y) / obs.sem
    r = np.where(pred.converged[:, None], r, FAILED_RESIDUAL)
    return r[obs.use]


def weighted_jacobian(model: CalibrationModel, obs: Observations, theta: np.ndarray,
                      solved: Solved | None = None) -> np.ndarray:
    """(R, P) Jacobian of :func:`residuals`."""
    _, jac = model.jacobian(theta, None if solved is None else solved.at(theta))
    jw = jac / obs.sem[..., None]
    return jw[obs.use]


class Solved:
    """The last spring-mass solution of a model, keyed by the parameter values (least_squares
    asks for the residuals and then the Jacobian at the same point: one solve serves both)."""

    def __init__(self, model: CalibrationModel) -> None:
        self.model = model
        self._key = b""
        self._value: tuple[Prediction, np.ndarray, np.ndarray] | None = None

    def at(self, theta: np.ndarray) -> tuple[Prediction, np.ndarray, np.ndarray]:
        """:meth:`CalibrationModel.solve` at ``theta`` (cached for the last theta)."""
        key = np.asarray(theta, dtype=float).tobytes()
        if self._value is None or key != self._key:
            self._key, self._value = key, self.model.solve(theta)
        return self._value


def describe_direction(v: np.ndarray, names: list[str], tol: float = 0.15) -> str:
    """A readable name of the parameter combination ``v`` (P,) (unit vector)."""
    v = v / np.max(np.abs(v)) if np.any(v) else v
    idx = [j for j in np.argsort(-np.abs(v)) if abs(v[j]) >= tol]
    if len(idx) == 1:
        return names[idx[0]]
    terms = []
    for j in idx:
        sign = "-" if v[j] < 0 else "+"
        terms.append(f"{sign} {abs(v[j]):.2f} {names[j]}")
    text = " ".join(terms)
    return text[2:] if text.startswith("+ ") else text


def analyse(jac_w: np.ndarray, residual_w: np.ndarray, names: list[str], n_springs: int
            ) -> tuple[np.ndarray, float, float, np.ndarray, int, float, list[str], list[str]]:
    """Covariance, chi2, Birge ratio, singular values, rank, condition and the names of the
    unidentified directions and parameters of a weighted Jacobian (R, P) at an optimum."""
    n_res, n_par = jac_w.shape
    _, s, vt = np.linalg.svd(jac_w, full_matrices=False)
    chi2 = float(residual_w @ residual_w)
    dof = max(n_res - n_par, 1)
    birge = max(1.0, chi2 / dof)
    tiny = s.max(initial=0.0) * 1e-12
    inv = np.where(s > tiny, 1.0 / np.maximum(s, tiny), 1.0 / tiny)
    cov = (vt.T * inv**2) @ vt * birge
    sigma_dir = inv * np.sqrt(birge)
    ident = sigma_dir <= IDENT_SIGMA_MAX
    rank = int(ident.sum())
    condition = float(s.max() / s.min()) if s.size and s.min() > 0 else float("inf")
    unidentified = [describe_direction(vt[i], names) for i in np.flatnonzero(~ident)]
    basis = vt[ident]  # (rank, P) identified directions

    def identified(a: np.ndarray) -> bool:
        """Whether combination ``a`` (P,) lies in the identified subspace."""
        rest = a - basis.T @ (basis @ a)
        return bool(np.linalg.norm(rest) <= 0.1 * np.linalg.norm(a))

    eye = np.eye(n_par)
    bad_params = [names[j] for j in range(n_par) if not identified(eye[j])]
    legs = [j for j in range(n_springs) if names[j].startswith("k_zz[")]
    per_foot_bad = [n for n in bad_params if n.startswith("k_zz[")]
    if per_foot_bad and len(legs) >= 2:
        mean_dir = np.zeros(n_par)
        mean_dir[legs] = 1.0 / len(legs)
        if identified(mean_dir):
            mean_sigma = float(np.linalg.norm((basis @ mean_dir) * sigma_dir[ident]))
            k_rank = int(np.linalg.matrix_rank(basis[:, legs], tol=0.1))
            unidentified.insert(0, (
                f"per-foot k_zz: the holds determine the mean k_zz (sigma "
                f"{100 * mean_sigma:.2g} %) and only {k_rank} of the {len(legs)} per-foot "
                f"combinations, not each foot's own value ({', '.join(per_foot_bad)} are not "
                "separated)"))
    return cov, chi2, birge, s, rank, condition, unidentified, bad_params


def identified_basis(model: CalibrationModel, obs: Observations, theta: np.ndarray
                     ) -> np.ndarray | None:
    """(P, r) orthonormal basis of the directions the data identify at ``theta`` judged by
    the sensor noise alone (no chi-square scaling: ``theta`` need not be an optimum), or None
    when every direction is identified."""
    _, s, vt = np.linalg.svd(weighted_jacobian(model, obs, theta), full_matrices=False)
    ok = s * IDENT_SIGMA_MAX >= 1.0
    return None if ok.all() else vt[ok].T


def fit(model: CalibrationModel, obs: Observations, theta0: np.ndarray, *,
        max_nfev: int = 50, tol: float = 1e-10, basis: np.ndarray | None = None) -> FitResult:
    """Weighted least squares from ``theta0`` (see module docstring).

    ``basis`` (P, r): move theta only within theta0 + span(basis) (the identified
    directions of a rank-deficient run: the unidentified combinations keep their starting
    values instead of wandering); the analysis at the optimum uses the full Jacobian.
    """
    if obs.n_used < 1:
        raise ValueError("no observations to fit")
    b = np.eye(theta0.size) if basis is None else basis
    cache = Solved(model)
    res = least_squares(lambda c: residuals(model, obs, theta0 + b @ c, cache),
                        np.zeros(b.shape[1]),
                        jac=lambda c: weighted_jacobian(model, obs, theta0 + b @ c, cache) @ b,
                        method="trf", xtol=tol, ftol=tol, gtol=tol, max_nfev=max_nfev)
    theta = theta0 + b @ np.asarray(res.x, dtype=float)
    jac_w = weighted_jacobian(model, obs, theta)
    r = residuals(model, obs, theta)
    names = model.layout.names
    cov, chi2, birge, s, rank, cond, unident, bad = analyse(jac_w, r, names,
                                                            model.layout.n_springs)
    failed = not bool(model.predict(theta).converged.all())
    return FitResult(theta=theta, cov=cov, jac_w=jac_w, residual_w=r, chi2=chi2,
                     dof=max(r.size - theta.size, 1), birge=birge, singular=s, rank=rank,
                     condition=cond, unidentified=unident, unidentified_params=bad,
                     converged=bool(res.status > 0) and not failed, nfev=int(res.nfev),
                     message=str(res.message))
