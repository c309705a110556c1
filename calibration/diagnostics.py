"""Checks of a fit by the holds themselves: leave-one-hold-out prediction and the bootstrap.

In: a :class:`~calibration.fit.FitResult` (weighted Jacobian J_w (R, P) and residuals r (R,)
at the optimum) and the hold of every residual row (R,). Out: :class:`HoldOut` (each hold
predicted by a fit to the others) and the bootstrap spread of theta over hold resamplings.

Both refits are one Gauss-Newton step from the optimum (the model is smooth and the fit
nearly linear there; ``tests/calibration`` checks the step against full refits):
  refit with row weights w:  delta = -(J^T W J)^+ J^T W r
Leave-one-hold-out: w = 0 on hold h's rows, 1 elsewhere; hold h is then predicted with
normalised residual r_h + J_h delta (in units of its standard errors).
Bootstrap over holds (the wild cluster bootstrap): every hold's residual vector is flipped
in sign at random (Rademacher weights, one per hold, seeded for reproducibility) and the fit
repeated, delta_b = -(J^T J)^+ J^T (s_b * r), with r each hold's leave-one-hold-out residual
(a hold's own fitted residual is shrunk by its leverage: a single-foot lift that alone fixes
a foot's stiffness fits itself almost exactly). Its spread estimates sigma from the residuals
actually seen, hold by hold, without trusting the sensors' noise model; unlike resampling
holds with replacement it keeps every pose in every replicate, so a run whose per-foot
information sits in a few single-foot lifts is not judged by replicates that lack them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calibration.fit import FitResult, Observations, fit
from calibration.model import CalibrationModel

BOOTSTRAP_SAMPLES = 400
BOOTSTRAP_SEED = 20110611


def _step(jac: np.ndarray, r: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Gauss-Newton steps (B, P) for row weights w (B, R)."""
    jtwj = np.einsum("ri,br,rj->bij", jac, w, jac)
    jtwr = np.einsum("ri,br,r->bi", jac, w, r)
    return -np.einsum("bij,bj->bi", np.linalg.pinv(jtwj, rcond=1e-12, hermitian=True), jtwr)


@dataclass(frozen=True)
class HoldOut:
    """Leave-one-hold-out predictions. normalised : (R,) residual of every row when its hold
    is left out of the fit (in its standard errors); delta : (H, P) theta shift per hold."""

    normalised: np.ndarray
    delta: np.ndarray


def leave_one_hold_out(result: FitResult, row_hold: np.ndarray, n_holds: int) -> HoldOut:
    """Each hold predicted by the fit to all the others (see module docstring)."""
    jac, r = result.jac_w, result.residual_w
    w = (row_hold[None, :] != np.arange(n_holds)[:, None]).astype(float)
    delta = _step(jac, r, w)
    pred = r + np.einsum("rp,rp->r", jac, delta[row_hold])
    return HoldOut(normalised=pred, delta=delta)


def bootstrap_signs(n_holds: int, samples: int = BOOTSTRAP_SAMPLES,
                    seed: int = BOOTSTRAP_SEED) -> np.ndarray:
    """(B, H) Rademacher weights, one per hold and replicate (seeded)."""
    rng = np.random.default_rng(seed)
    return rng.choice(np.array([-1.0, 1.0]), size=(samples, n_holds))


def bootstrap_theta(result: FitResult, row_hold: np.ndarray, n_holds: int,
                    residual: np.ndarray | None = None, *, samples: int = BOOTSTRAP_SAMPLES,
                    seed: int = BOOTSTRAP_SEED) -> np.ndarray:
    """(B, P) theta of ``samples`` wild-bootstrap replicates over the holds; ``residual``
    (R,) are the residuals to flip (default: the fit's; the leave-one-hold-out residuals
    undo the shrinking of a hold's residuals by its own leverage)."""
    signs = bootstrap_signs(n_holds, samples, seed)
    jac = result.jac_w
    r = result.residual_w if residual is None else residual
    pinv = np.linalg.pinv(jac, rcond=1e-12)  # (P, R)
    delta = -(signs[:, row_hold] * r[None, :]) @ pinv.T
    return result.theta[None, :] + delta


def bootstrap_refits(model: CalibrationModel, obs: Observations, result: FitResult,
                     row_hold: np.ndarray, residual: np.ndarray, *, samples: int = 20,
                     seed: int = BOOTSTRAP_SEED) -> np.ndarray:
    """(B, P) the same wild-bootstrap replicates as :func:`bootstrap_theta` (its first
    ``samples``), each a full nonlinear refit of resampled data y* = m(theta) - s_b r sem:
    the check of the one-step replicates (tests, benchmark; too slow for every run)."""
    signs = bootstrap_signs(obs.y.shape[0], BOOTSTRAP_SAMPLES, seed)[:samples]
    pred = model.predict(result.theta).stacked()
    out = np.empty((samples, result.theta.size))
    for b in range(samples):  # one least-squares fit per replicate
        y = obs.y.copy()
        y[obs.use] = pred[obs.use] - signs[b, row_hold] * residual * obs.sem[obs.use]
        replica = Observations(y=y, sem=obs.sem, use=obs.use, labels=obs.labels)
        out[b] = fit(model, replica, result.theta).theta
    return out
