"""The result of a spring calibration: :class:`Calibration` (a frozen, documented container).

In: built by :func:`calibration.api.calibrate`. Out: the fitted
:class:`~pipeline.statics.springs.Springs` with their uncertainty, the identifiability
analysis, per-hold residuals and the hold-out checks; :meth:`Calibration.to_dict` gives a
JSON-ready dict (the ``[fit]`` table of the springs file and the report's input).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.fileio.jsonsafe import json_safe
from pipeline.statics.springs import Springs


@dataclass(frozen=True, eq=False)
class Calibration:
    """Fitted tire springs of one calibration run (L feet, P fitted parameters).

    springs : the fitted springs (k_xx = k_yy = k_zz where the tangential springs are not
        fitted: the springs file's isotropic default).
    mode : ``"laser"`` (corner heights and/or tire compressions) or ``"imu"`` (body tilt).
    model : ``"linear"`` or ``"two_stage"``.
    k_zz_sigma_n_per_m : (L,) 1-sigma of k_zz, N/m (from the weighted Jacobian).
    k_xx_sigma, k_yy_sigma : (L,) N/m, or None when the tangential springs are not fitted.
    k_zz2_sigma_n_per_m, f_break_sigma_n : scalars for the two-stage model, else None.
    parameter_names : (P,) names (``k_zz[leg1]``, ..., ``imu_mount_x``); parameters are
        ln(k) for stiffnesses, so ``correlation`` (P, P) is that of the relative errors.
    rank : identified parameter directions (sigma below 10 %); condition_number : s_max /
        s_min of the weighted Jacobian; identifiable : rank == P; unidentified : names of
        the parameters or combinations the holds cannot separate.
    holds : one ``{index, t_start, t_end, n_samples}`` per hold (s, joint-state clock).
    residuals : one ``{hold, sensor, measured, predicted, sigma, normalised, loho}`` per
        hold and sensor used (m for lasers, dimensionless up-vector components for the IMU;
        ``loho``: normalised residual when that hold is left out of the fit).
    loho_error : leave-one-hold-out summary (``rms_normalised``, ``max_abs_normalised``,
        ``worst_hold``, per-sensor-kind ``rms`` in the measurement's unit).
    bootstrap_sigma : (L,) k_zz spread, N/m, over 400 wild-bootstrap replicates of the holds
        (each hold's residuals flipped in sign at random: :mod:`calibration.diagnostics`).
    chi2, dof : weighted residual sum of squares and its degrees of freedom; sigma_scale :
        the factor (>= 1) applied to the sigmas because chi2/dof exceeded 1.
    imu_mount_rad : (3,) fitted IMU mounting rotation vector (IMU mode), else None;
        imu_mount_sigma_rad (3,) its 1-sigma. Both go into the springs file's ``[imu]`` table.
    tangential : ``"fitted"`` or ``"k_zz"`` (tied, not identified by the holds).
    payload_kg, rig : what the fit assumed. warnings : one line per problem found.
    converged : the least-squares fit converged and every hold has a stable solution.
    """

    springs: Springs
    mode: str
    model: str
    k_zz_sigma_n_per_m: np.ndarray
    k_xx_sigma: np.ndarray | None
    k_yy_sigma: np.ndarray | None
    correlation: np.ndarray
    parameter_names: list[str]
    rank: int
    condition_number: float
    identifiable: bool
    unidentified: list[str]
    holds: list[dict[str, Any]]
    residuals: list[dict[str, Any]]
    loho_error: dict[str, Any]
    bootstrap_sigma: np.ndarray
    warnings: list[str]
    converged: bool
    chi2: float = float("nan")
    dof: int = 0
    sigma_scale: float = 1.0
    k_zz2_sigma_n_per_m: float | None = None
    f_break_sigma_n: float | None = None
    imu_mount_rad: np.ndarray | None = None
    imu_mount_sigma_rad: np.ndarray | None = None
    tangential: str = "k_zz"
    payload_kg: float = 0.0
    rig: str = "default"
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def n_legs(self) -> int:
        """L."""
        return self.springs.n_legs

    def sigma_dict(self) -> dict[str, np.ndarray]:
        """key -> (L,) 1-sigma in N/m for the springs file (``k_zz``, ``k_xx``, ...)."""
        out = {"k_zz": np.asarray(self.k_zz_sigma_n_per_m)}
        if self.k_xx_sigma is not None and self.k_yy_sigma is not None:
            out["k_xx"] = np.asarray(self.k_xx_sigma)
            out["k_yy"] = np.asarray(self.k_yy_sigma)
        if self.k_zz2_sigma_n_per_m is not None:
            out["k_zz2"] = np.full(self.n_legs, self.k_zz2_sigma_n_per_m)
        if self.f_break_sigma_n is not None:
            out["f_break_n"] = np.full(self.n_legs, self.f_break_sigma_n)
        return out

    def residual_rms_per_hold(self) -> list[float]:
        """(H,) rms normalised residual of each hold (NaN for a hold without residuals)."""
        out = []
        for h in range(len(self.holds)):
            r = [x["normalised"] for x in self.residuals if x["hold"] == h]
            out.append(float(np.sqrt(np.mean(np.square(r)))) if r else float("nan"))
        return out

    def fit_summary(self) -> dict[str, Any]:
        """The compact summary written as the springs file's ``[fit]`` table."""
        return json_safe({
            "mode": self.mode, "model": self.model, "n_holds": len(self.holds),
            "rank": self.rank, "n_parameters": len(self.parameter_names),
            "condition_number": self.condition_number, "identifiable": self.identifiable,
            "unidentified": self.unidentified, "chi2": self.chi2, "dof": self.dof,
            "sigma_scale": self.sigma_scale, "converged": self.converged,
            "tangential": self.tangential, "payload_kg": self.payload_kg, "rig": self.rig,
            "parameter_names": self.parameter_names,
            "correlation": np.round(self.correlation, 4),
            "bootstrap_k_zz_sigma": self.bootstrap_sigma,
            "loho_rms_normalised": self.loho_error.get("rms_normalised"),
            "loho_rms": self.loho_error.get("rms"),
            "residual_rms_per_hold": self.residual_rms_per_hold(),
            "warnings": self.warnings,
            "holds": self.holds,
        })

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of everything (N/m, N, m, s; NaN/inf become None)."""
        s = self.springs
        springs: dict[str, Any] = {
            "model": self.model, "k_xx": s.k_xx_n_per_m, "k_yy": s.k_yy_n_per_m,
            "k_zz": s.k_zz_n_per_m,
        }
        if s.k_zz2_n_per_m is not None:
            springs["k_zz2"] = s.k_zz2_n_per_m
            springs["f_break_n"] = s.f_break_n
        return json_safe({
            "springs": springs, "mode": self.mode, "model": self.model,
            "k_zz_sigma_n_per_m": self.k_zz_sigma_n_per_m, "k_xx_sigma": self.k_xx_sigma,
            "k_yy_sigma": self.k_yy_sigma, "k_zz2_sigma_n_per_m": self.k_zz2_sigma_n_per_m,
            "f_break_sigma_n": self.f_break_sigma_n,
            "correlation": self.correlation, "parameter_names": self.parameter_names,
            "rank": self.rank, "condition_number": self.condition_number,
            "identifiable": self.identifiable, "unidentified": self.unidentified,
            "holds": self.holds, "residuals": self.residuals, "loho_error": self.loho_error,
            "bootstrap_sigma": self.bootstrap_sigma, "warnings": self.warnings,
            "converged": self.converged, "chi2": self.chi2, "dof": self.dof,
            "sigma_scale": self.sigma_scale, "imu_mount_rad": self.imu_mount_rad,
            "tangential": self.tangential, "payload_kg": self.payload_kg, "rig": self.rig,
            "extra": self.extra,
        })
