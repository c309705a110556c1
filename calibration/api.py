"""``calibrate``: a calibration log's telemetry -> fitted tire springs with their uncertainty.

In: a :class:`~pipeline.ingest.telemetry.Telemetry`, the :class:`~pipeline.robot.model.Robot`
(any number of legs L), optionally a :class:`~calibration.rig.Rig` with one corner per leg
(default: :func:`~calibration.rig.default_rig`, the robot file's rig, ATHLETE's simulator
corners, or none), the mode, the vertical spring model and the payload carried during the
run. Out: a :class:`~calibration.result.Calibration`.

Steps (thesis 2.5 made automatic; the model is thesis 2.2.2's spring-mass contact model):
  1. holds: still periods >= 1 s, every sensor averaged with its standard error
     (:mod:`calibration.holds`); the unsagged stance of each hold from its joint angles
     (:mod:`calibration.stance`);
  2. mode: ``laser`` when the log has corner heights or tire compressions in the holds, else
     ``imu`` (the up vector of the IMU, x/y components, with the IMU mounting as nuisance,
     starting from the IMU link's rotation in {R} from the URDF); a robot without a rig
     (no ``--rig``, no ``[defaults] rig``, not ATHLETE) is calibrated in ``imu`` mode, its
     Range readings unused (said in the warnings);
  3. fit per-foot k_zz (k_xx = k_yy = k_zz) by weighted least squares (:mod:`calibration.fit`);
     fit per-foot k_xx = k_yy too when the holds identify them at that optimum; with
     ``model="auto"`` try the two-stage vertical model when chi-square rejects the linear one
     (p < 1e-3) and keep it when it is significantly better;
  4. uncertainty, identifiability, leave-one-hold-out and bootstrap
     (:mod:`calibration.diagnostics`). If the holds cannot separate the constants,
     :class:`~calibration.errors.UnidentifiedError` is raised (carrying the flagged result)
     unless ``allow_unidentified``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.special import chdtrc

from calibration.diagnostics import bootstrap_theta, leave_one_hold_out
from calibration.errors import (
    CalibrationError,
    CalibrationModeError,
    FitError,
    NoHoldsError,
    UnidentifiedError,
)
from calibration.fit import (
    IDENT_SIGMA_MAX,
    FitResult,
    Observations,
    analyse,
    fit,
    identified_basis,
    weighted_jacobian,
)
from calibration.holds import HoldData, SensorBlock, average_holds
from calibration.model import CalibrationModel
from calibration.params import Layout
from calibration.result import Calibration
from calibration.rig import Rig, default_rig
from calibration.stance import stance
from pipeline.errors import StaticsError
from pipeline.estimate.imu_mounting import nominal_mounting_rotvec
from pipeline.ingest.telemetry import Telemetry
from pipeline.robot.model import Robot
from pipeline.statics.springs import Springs

MODES = ("auto", "laser", "imu")
MODELS = ("auto", "linear", "two_stage")
MIN_HOLDS = 2
LINEAR_REJECT_P = 1e-3
"""chi-square p-value below which the linear vertical model is rejected (model="auto")."""
POOR_FIT_CHI2 = 3.0
"""chi2 / dof above which the result is flagged as a poor fit."""
MAX_REFUSED_FRACTION = 0.5
"""A sensor with more of its in-hold readings outside the plausible range is not used."""


def _say(progress: Callable[[str], None] | None, msg: str) -> None:
    if progress is not None:
        progress(msg)


def _usable(block: SensorBlock, what: str, warnings: list[str]) -> np.ndarray:
    """(H, S) entries of ``block`` fit for use; sensors mostly out of range are dropped."""
    use = np.isfinite(block.mean) & np.isfinite(block.sem) & (block.sem > 0)
    for j, sid in enumerate(block.ids):
        bad = block.refused.get(sid, 0)
        good = block.n[:, j].sum()
        if bad and bad > MAX_REFUSED_FRACTION * (bad + good):
            use[:, j] = False
            warnings.append(f"{what} {sid} is not used: most of its readings are outside the "
                            "plausible range (check the sensor)")
    return use


def observations(hd: HoldData, n_legs: int, mode: str, tire_ids: tuple[int, ...],
                 warnings: list[str]) -> Observations:
    """The measurement set of ``mode`` aligned with the model's stacked predictions
    (corners by rig order, tires by leg, up vector x, y, z)."""
    h = hd.n_holds
    tire_mean = np.full((h, n_legs), np.nan)
    tire_sem = np.full((h, n_legs), np.nan)
    tire_use = np.zeros((h, n_legs), dtype=bool)
    t_use = _usable(hd.tire, "tire sensor", warnings)
    for j, sid in enumerate(hd.tire.ids):
        if sid in tire_ids:
            tire_mean[:, sid - 1] = hd.tire.mean[:, j]
            tire_sem[:, sid - 1] = hd.tire.sem[:, j]
            tire_use[:, sid - 1] = t_use[:, j]
    y = np.concatenate([hd.corner.mean, tire_mean, hd.up.mean], axis=1)
    sem = np.concatenate([hd.corner.sem, tire_sem, hd.up.sem], axis=1)
    use = np.zeros(y.shape, dtype=bool)
    n_c = hd.corner.mean.shape[1]
    if mode == "laser":
        use[:, :n_c] = _usable(hd.corner, "corner laser", warnings)
        use[:, n_c:n_c + n_legs] = tire_use
    else:
        up_use = np.isfinite(hd.up.mean) & np.isfinite(hd.up.sem) & (hd.up.sem > 0)
        use[:, -3:-1] = up_use[:, :2]  # x, y: the tilt; z = 1 - O(tilt^2) adds nothing
    labels = (tuple(f"corner_{k}" for k in hd.corner.ids)
              + tuple(f"tire_{k}" for k in range(1, n_legs + 1)) + ("up_x", "up_y", "up_z"))
    return Observations(y=np.where(use, y, 0.0), sem=np.where(use, sem, 1.0), use=use,
                        labels=labels)


def choose_mode(hd: HoldData, mode: str, source: str) -> str:
    """``laser`` or ``imu`` from what the holds contain (see module docstring)."""
    lasers = hd.corner.available or hd.tire.available
    imu = hd.up.available
    if mode == "laser" and not lasers:
        raise CalibrationModeError(
            f"{source}: --mode laser needs corner heights or tire compressions "
            "(sensor_msgs/Range) during the holds, and the log has none; use --mode imu")
    if mode == "imu" and not imu:
        raise CalibrationModeError(f"{source}: --mode imu needs IMU attitude during the holds, "
                                   "and the log has none")
    if mode == "auto":
        if not (lasers or imu):
            raise CalibrationModeError(
                f"{source}: the holds have neither calibration lasers nor IMU attitude; "
                "nothing to calibrate against")
        return "laser" if lasers else "imu"
    return mode


def _feet(legs: np.ndarray) -> str:
    return ("foot " if legs.size == 1 else "feet ") + ", ".join(map(str, legs.tolist()))


def _check_feet(planted: np.ndarray, warnings: list[str]) -> None:
    """Warn about feet never unloaded (never lifted) and feet never on the ground."""
    never_up = np.flatnonzero(planted.all(axis=0)) + 1
    never_down = np.flatnonzero(~planted.any(axis=0)) + 1
    if never_up.size:
        warnings.append(f"{_feet(never_up)} never unloaded (lifted) in any hold: per-foot "
                        "stiffness then rests on the shifted and tilted poses alone")
    if never_down.size:
        warnings.append(f"{_feet(never_down)} off the ground in every hold: no stiffness can "
                        "be calibrated there")


def _run_fit(model: CalibrationModel, obs: Observations, theta0: np.ndarray) -> FitResult:
    """Fit from ``theta0``; in the identified subspace only when the run is rank-deficient
    there (and again in full when the optimum turns out to identify every direction)."""
    try:
        basis = identified_basis(model, obs, theta0)
        result = fit(model, obs, theta0, basis=basis)
        if basis is not None and not result.unidentified:
            result = fit(model, obs, result.theta)
        return result
    except StaticsError as err:
        raise FitError(f"the spring-mass model has no solution for these holds: {err}") from err


def _tangential(model: CalibrationModel, obs: Observations, base: FitResult, n_legs: int,
                layout: Layout) -> FitResult | None:
    """Fit k_xx = k_yy per foot when the holds identify them at the tied optimum."""
    lay_t = Layout(n_legs, tangential=True, two_stage=layout.two_stage,
                   imu_mount=layout.imu_mount)
    theta = np.concatenate([base.theta[:n_legs], base.theta[:n_legs], base.theta[n_legs:]])
    m_t = CalibrationModel(model.stance, model.weight_n, model.corners_base_m, lay_t)
    jw = weighted_jacobian(m_t, obs, theta)
    r = base.residual_w
    cov = analyse(jw, r, lay_t.names, lay_t.n_springs)[0]
    sig_t = np.sqrt(np.diag(cov))[n_legs:2 * n_legs]
    if not np.all(sig_t <= IDENT_SIGMA_MAX):
        return None
    return _run_fit(m_t, obs, theta)


def _two_stage(model: CalibrationModel, obs: Observations, base: FitResult, layout: Layout
               ) -> tuple[CalibrationModel, FitResult]:
    lay2 = Layout(layout.n_legs, tangential=layout.tangential, two_stage=True,
                  imu_mount=layout.imu_mount)
    pred = model.predict(base.theta)
    load = float(np.nanmax(pred.forces_world_n[..., 2]))
    n_s = layout.n_springs
    k_mean = float(np.mean(np.exp(base.theta[:layout.n_legs])))
    theta0 = np.concatenate([base.theta[:n_s], np.log([3.0 * k_mean, 0.8 * load]),
                             base.theta[n_s:]])
    m2 = CalibrationModel(model.stance, model.weight_n, model.corners_base_m, lay2)
    return m2, _run_fit(m2, obs, theta0)


def _residual_records(obs: Observations, pred_stacked: np.ndarray, loho: np.ndarray
                      ) -> list[dict[str, Any]]:
    hh, mm = np.nonzero(obs.use)
    out = []
    for row, (h, m) in enumerate(zip(hh.tolist(), mm.tolist(), strict=True)):
        out.append({"hold": h, "sensor": obs.labels[m], "measured": float(obs.y[h, m]),
                    "predicted": float(pred_stacked[h, m]), "sigma": float(obs.sem[h, m]),
                    "normalised": float((pred_stacked[h, m] - obs.y[h, m]) / obs.sem[h, m]),
                    "loho": float(loho[row])})
    return out


def _loho_summary(obs: Observations, loho: np.ndarray) -> dict[str, Any]:
    hh, mm = np.nonzero(obs.use)
    kinds = np.array([obs.labels[m].split("_")[0] for m in mm])
    phys = loho * obs.sem[hh, mm]
    per_hold = np.array([np.sqrt(np.mean(loho[hh == h] ** 2)) if np.any(hh == h) else np.nan
                         for h in range(obs.y.shape[0])])
    out: dict[str, Any] = {
        "rms_normalised": float(np.sqrt(np.mean(loho**2))),
        "max_abs_normalised": float(np.max(np.abs(loho))),
        "worst_hold": int(np.nanargmax(per_hold)),
        "per_hold_rms_normalised": per_hold.tolist(),
        "rms": {}, "units": {"corner": "m", "tire": "m", "up": "1 (rad of tilt)"},
    }
    for kind in sorted(set(kinds.tolist())):
        out["rms"][kind] = float(np.sqrt(np.mean(phys[kinds == kind] ** 2)))
    return out


def calibrate(telemetry: Telemetry, robot: Robot, *, rig: Rig | None = None,
              mode: str = "auto", model: str = "auto", payload_kg: float = 0.0,
              allow_unidentified: bool = False,
              progress: Callable[[str], None] | None = None) -> Calibration:
    """Fit the tire springs of ``robot`` to a calibration run (see module docstring).

    ``payload_kg`` > 0 is the payload carried during the run (it replaces
    ``robot.payload_kg``). ``progress`` receives one line per step. Raises
    :class:`~calibration.errors.CalibrationError` subclasses naming what is wrong.
    """
    if mode not in MODES:
        raise CalibrationError(f"unknown mode {mode!r}; use one of {', '.join(MODES)}")
    if model not in MODELS:
        raise CalibrationError(f"unknown spring model {model!r}; use one of {', '.join(MODELS)}")
    if payload_kg:
        robot = robot.with_payload(payload_kg)
    source = telemetry.metadata.source or "the log"
    warnings: list[str] = []
    rig = rig if rig is not None else default_rig(robot)
    if rig is None:
        if mode == "laser":
            raise CalibrationModeError(
                f"{source}: --mode laser needs the rig's corner positions and {robot.name} "
                "has no rig file; give --rig FILE (one corner per leg) or use --mode imu")
        rig = Rig(corner_ids=(), corners_base_m=np.zeros((0, 3)), tire_ids=(), source="none")
        if telemetry.corner_heights or telemetry.tire_compressions:
            warnings.append(f"{robot.name} has no rig file: the log's calibration Range "
                            "readings are not used (IMU-only mode); give --rig FILE for laser "
                            "mode")
    elif len(rig.corner_ids) != robot.n_legs:
        raise CalibrationError(f"rig {rig.source} has {len(rig.corner_ids)} corners but "
                               f"{robot.name} has {robot.n_legs} legs; a rig gives one corner "
                               "per leg")
    hd = average_holds(telemetry, rig)
    warnings += hd.warnings
    if hd.n_holds < MIN_HOLDS:
        raise NoHoldsError(f"{source}: only {hd.n_holds} still hold found; a calibration needs "
                           "several poses, each held still for a second or more")
    chosen = choose_mode(hd, mode, source)
    if rig.source == "none":
        _say(progress, f"{robot.name} has no rig: IMU-only mode")
    _say(progress, f"{hd.n_holds} holds, mode {chosen}")
    st = stance(robot, hd.q_rad)
    _check_feet(st.planted, warnings)
    obs = observations(hd, robot.n_legs, chosen, rig.tire_ids, warnings)
    if obs.n_used == 0:
        raise CalibrationModeError(f"{source}: no usable {chosen} readings in the holds")
    layout = Layout(robot.n_legs, imu_mount=chosen == "imu")
    cm = CalibrationModel(st, robot.weight_n, rig.corners_base_m, layout)
    k0 = Springs.uniform(robot.n_legs) if robot.default_k_zz_n_m is None else \
        Springs.uniform(robot.n_legs, robot.default_k_zz_n_m)
    result = _run_fit(cm, obs, layout.initial(k0, nominal_mounting_rotvec(robot)))
    _say(progress, f"linear fit: chi2/dof {result.chi2 / result.dof:.3g}")
    tang = _tangential(cm, obs, result, robot.n_legs, layout)
    if tang is not None:
        layout = Layout(robot.n_legs, tangential=True, imu_mount=layout.imu_mount)
        cm = CalibrationModel(st, robot.weight_n, rig.corners_base_m, layout)
        result = tang
    chosen_model = "linear"
    p_linear = float(chdtrc(result.dof, result.chi2))
    if model == "two_stage" or (model == "auto" and p_linear < LINEAR_REJECT_P):
        try:
            cm2, res2 = _two_stage(cm, obs, result, layout)
        except FitError as err:
            if model == "two_stage":
                raise
            warnings.append(f"the linear spring model fits poorly and the two-stage fit "
                            f"failed ({err})")
            return _assemble(cm, obs, result, hd, chosen, "linear", warnings, robot, rig,
                             allow_unidentified)
        better = chdtrc(2, max(result.chi2 - res2.chi2, 0.0)) < LINEAR_REJECT_P
        if model == "two_stage" or (better and not res2.unidentified_params):
            cm, result, layout, chosen_model = cm2, res2, cm2.layout, "two_stage"
            _say(progress, f"two-stage fit: chi2/dof {result.chi2 / result.dof:.3g}")
        else:
            warnings.append(f"the linear spring model fits poorly (chi2/dof "
                            f"{result.chi2 / result.dof:.3g}) and the two-stage model is "
                            "no significant improvement (or not identified by these holds)")
    return _assemble(cm, obs, result, hd, chosen, chosen_model, warnings, robot, rig,
                     allow_unidentified)


def _assemble(cm: CalibrationModel, obs: Observations, result: FitResult, hd: HoldData,
              mode: str, model: str, warnings: list[str], robot: Robot, rig: Rig,
              allow_unidentified: bool) -> Calibration:
    layout = cm.layout
    n = robot.n_legs
    pred = cm.predict(result.theta)
    hh, _ = np.nonzero(obs.use)
    loho = leave_one_hold_out(result, hh, hd.n_holds)
    boot = bootstrap_theta(result, hh, hd.n_holds, loho.normalised)
    springs = layout.springs(result.theta)
    sig = result.sigma
    kzz_sigma = springs.k_zz_n_per_m * sig[:n]
    kt = layout.k_t_slice
    kt_sigma = None if kt is None else springs.k_xx_n_per_m * sig[kt]
    two = layout.two_stage and springs.k_zz2_n_per_m is not None and springs.f_break_n is not None
    k2_sigma = f_sigma = None
    if two:
        assert springs.k_zz2_n_per_m is not None and springs.f_break_n is not None
        k2_sigma = float(springs.k_zz2_n_per_m[0] * sig[layout.n_springs - 2])
        f_sigma = float(springs.f_break_n[0] * sig[layout.n_springs - 1])
    ratio = result.chi2 / result.dof
    if ratio > POOR_FIT_CHI2:
        warnings.append(f"the model does not fit the data: chi2/dof = {ratio:.3g} (residuals "
                        "well above the sensor noise); check the rig file, the payload and the "
                        "worst holds in the residuals; sigmas are scaled up by "
                        f"{np.sqrt(result.birge):.3g}")
    if not result.converged:
        warnings.append(f"the least-squares fit did not converge ({result.message})")
    identifiable = result.rank == layout.size and not result.unidentified
    cal = Calibration(
        springs=springs, mode=mode, model=model, k_zz_sigma_n_per_m=kzz_sigma,
        k_xx_sigma=kt_sigma, k_yy_sigma=kt_sigma, correlation=result.correlation,
        parameter_names=layout.names, rank=result.rank,
        condition_number=result.condition, identifiable=identifiable,
        unidentified=list(result.unidentified), holds=hd.records(),
        residuals=_residual_records(obs, pred.stacked(), loho.normalised),
        loho_error=_loho_summary(obs, loho.normalised),
        bootstrap_sigma=springs.k_zz_n_per_m * np.std(boot[:, :n], axis=0, ddof=1),
        warnings=warnings, converged=result.converged, chi2=result.chi2, dof=result.dof,
        sigma_scale=float(np.sqrt(result.birge)), k_zz2_sigma_n_per_m=k2_sigma,
        f_break_sigma_n=f_sigma,
        imu_mount_rad=layout.mount_rotvec(result.theta) if layout.imu_mount else None,
        imu_mount_sigma_rad=np.asarray(sig[-3:], float) if layout.imu_mount else None,
        tangential="fitted" if layout.tangential else "k_zz", payload_kg=robot.payload_kg,
        rig=rig.source,
        extra={"nfev": result.nfev, "singular_values": result.singular,
               "n_residuals": int(result.residual_w.size),
               "sensor_sigma": {"corner": hd.corner.sigma, "tire": hd.tire.sigma,
                                "up": hd.up.sigma}},
    )
    if not identifiable and not allow_unidentified:
        raise UnidentifiedError(
            "the holds cannot separate the spring constants: "
            + "; ".join(result.unidentified or ["rank deficient"])
            + ". Add asymmetric poses or single-foot lifts to the run, or pass "
              "--allow-unidentified to write the per-foot values anyway", calibration=cal)
    return cal
