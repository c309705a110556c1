"""The estimate stage's entry point: a field log's Telemetry -> :class:`Estimate` (thesis ch. 7).

In: :class:`~pipeline.ingest.telemetry.Telemetry` (any joint order naming the robot's joints),
a :class:`~pipeline.robot.model.Robot`, optional springs (default 4 kgf/mm on every axis of
every foot), payload (kg, at the chassis CoM or at ``payload_xyz_m`` in {R}). Out: an
:class:`~pipeline.estimate.container.Estimate`. Never reads a plan or a truth sidecar.

Thesis §7.2: tau_hat = tau_grav(q_m) - J_m^T F_hat (eq. 7.1 with eq. 2.19) from the measured
joint angles and the spring-mass forces of ch. 2. The thesis took the body attitude from the
IMU quaternion; here roll, pitch and height come from the planted feet (the support plane,
which is what the spring model needs: the feet's lift heights) and the IMU is the
cross-check that takes over where the kinematics cannot decide.

Pipeline (one module each):
1. ``smoothing``: encoder angles smoothed (cubic Savitzky-Golay over 0.25 s);
2. ``motion``: which feet move in {R} (own moves vs body shifts);
3. ``ground`` + ``support``: the footfalls from each foot's own motion (a foot that lands
   above or below the others is planted) with the ground height of each from its
   touchdown, then the plane of the planted wheel centres lowered by their ground heights
   and every foot's clearance over its own ground (eq. 2.10's lift heights);
4. ``kinematic_pose``/``odometry``: pre-sag roll, pitch, height from the plane; x, y, yaw by
   leg odometry anchored on the planted feet;
5. ``statics_pass``: spring-mass forces and sag (eqs. 2.5-2.14), sagged pose, torques
   tau = tau_grav - J^T F (eq. 2.19), ratios, pseudo-inverse forces beside them;
6. ``imu_mounting``: the IMU taken into {R} (its mounting given or measured on the resting,
   coplanar stances); ``imu_check`` with ``attitude``: IMU + gyro Kalman filter / RTS
   smoother (filterpy) -> tilt disagreement, yaw drift; it carries the attitude where the
   kinematics cannot (no support plane, or planted feet that are not coplanar: the statics
   are then solved again with the IMU's tilt, the sag rotation taken off);
7. ``still`` + ``torque_sensors``: bias from the still periods (joints and body at rest
   for at least 1 s), flagged sensors, measured torque;
8. ``moves``: lift / swing / plant / shift and steps with their peak torque ratios.
Steps 1-4 are :func:`pipeline.estimate.prepare.prepare_estimate` (with
:func:`pipeline.estimate.pose_pass.pose_prefix`), 5-6 :func:`pipeline.estimate.pose_pass.pose_pass`;
this module adds 7-8 (:func:`estimate_prepared`; :func:`estimate` is the two halves in turn). A log
holding several walks (``segments``) is estimated walk by walk and joined.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from pipeline.estimate.checks import BLAS_THREADS
from pipeline.estimate.checks import MIN_SAMPLES as MIN_SAMPLES
from pipeline.estimate.container import Estimate, EstimatedMove, EstimatedSegment
from pipeline.estimate.ground import footfall_records
from pipeline.estimate.moves import MoveSpan, find_moves, renumbered, summarise, with_measured_peaks
from pipeline.estimate.pose_pass import PosePass, pose_pass
from pipeline.estimate.prepare import Options, Prepared, prepare_estimate
from pipeline.estimate.segments import describe
from pipeline.estimate.slip import find_slips, level_positions
from pipeline.estimate.stiffness import (
    Stiffness,
    footfall_stiffness,
    not_learned,
    with_stiffness,
)
from pipeline.estimate.still import still_periods
from pipeline.estimate.terrain import terrain_record
from pipeline.estimate.torque_sensors import (
    SensorCheck,
    check_sensors,
)
from pipeline.ingest.telemetry import Telemetry
from pipeline.robot.identity import robot_identity
from pipeline.robot.model import Robot
from pipeline.statics.springs import Springs
from pipeline.statics.torques import critical_joint, torque_ratios

DEFAULT_SPRINGS_SOURCE = "default 4 kgf/mm"
"""The springs source of ATHLETE's default springs (another robot's names its ``k_zz``)."""

ProgressFn = Callable[[int, int], None]


def _measured_ratios(tau_measured: np.ndarray, robot: Robot, loaded: np.ndarray,
                     valid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ratio = torque_ratios(tau_measured, robot.tau_max_nm)
    crit = critical_joint(np.where(np.isfinite(ratio), ratio, -np.inf), loaded,
                          robot.joints_per_leg)
    ok = valid & np.isfinite(crit.max_ratio)
    return ratio, np.where(ok, crit.max_ratio, np.nan), np.where(ok, crit.joint_index, -1)


@dataclass(frozen=True)
class _Sensors:
    """The torque sensors judged (step 7): ``check`` (bias, sigma, flags, the measured torque
    (N, J) N m), measured torque ratios (N, J), their peak (N,) and its joint (N,) (-1 where
    not valid), and one warning per flagged sensor; ``tau_measured_nm`` is ``check``'s."""

    check: SensorCheck
    tau_measured_nm: np.ndarray
    ratio: np.ndarray
    max_ratio: np.ndarray
    critical: np.ndarray
    warnings: tuple[str, ...]


def _judged_sensors(telemetry: Telemetry, cols: np.ndarray, robot: Robot, tau_nm: np.ndarray,
                    still: np.ndarray, valid: np.ndarray, in_contact: np.ndarray,
                    judge: bool) -> _Sensors:
    """The logged effort (N, J) against the model's torque ``tau_nm`` (N, J) N m
    (:func:`~pipeline.estimate.torque_sensors.check_sensors`) and the measured ratios."""
    effort = np.asarray(telemetry.effort, dtype=float)[:, cols]
    sensors = check_sensors(effort, tau_nm, still, valid, robot.tau_max_nm, robot.joint_names,
                            judge=judge)
    assert sensors.tau_measured_nm is not None
    ratio_m, max_m, crit_m = _measured_ratios(sensors.tau_measured_nm, robot, in_contact, valid)
    return _Sensors(sensors, sensors.tau_measured_nm, ratio_m, max_m, crit_m, tuple(
        f"torque sensor {f['joint']} looks {f['reason']}: its effort does not "
        "follow the model's torque within its noise; check the sensor" for f in sensors.flagged))


def _still_mask(t_rel: np.ndarray, q_logged: np.ndarray, gyro: np.ndarray | None,
                q_span_rad: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """(N,) bool: valid samples inside a still period (step 7; ``q_logged`` (N, J) rad as
    logged, ``gyro`` (N, 3) rad/s in {R} or None without an IMU, ``q_span_rad`` (J,) the
    log's still span per joint)."""
    still = np.zeros(len(t_rel), dtype=bool)
    for p in still_periods(t_rel, q_logged, gyro, q_span_rad=q_span_rad):
        still[p.start_index:p.end_index] = True
    return still & valid


def _plant_ends(moves: tuple[EstimatedMove, ...] | list[EstimatedMove]
                ) -> dict[int, list[tuple[float, int]]]:
    """Per 1-based leg, (end time s, step) of each of its plants."""
    plants: dict[int, list[tuple[float, int]]] = {}
    for m in moves:
        if m.kind == "plant":
            plants.setdefault(m.leg, []).append((m.t_end, m.step))
    return plants


def _ground_stiffness(pp: PosePass, spans: list[MoveSpan], t: np.ndarray, robot: Robot,
                      springs: Springs, forces: np.ndarray, source: str) -> Stiffness:
    """Every footfall's stiffness learned from the walk (:mod:`pipeline.estimate.stiffness`):
    the lifts and plants (partial loads) left out."""
    transitions = np.zeros(len(t), dtype=bool)
    for sp in spans:
        if sp.kind in ("lift", "plant"):
            transitions[sp.start:sp.end + 1] = True
    return footfall_stiffness(t, pp.imu.quat_xyzw, pp.geometry.centres,
                              pp.support.normal_body, pp.geometry.com_body,
                              pp.ground, transitions, pp.geometry.resolvable, robot.weight_n,
                              robot.wheel_radius_m, springs, forces[..., 2], source)


@threadpool_limits.wrap(limits=BLAS_THREADS, user_api="blas")
def estimate(telemetry: Telemetry, robot: Robot, *, springs: Springs | None = None,
             payload_kg: float = 0.0, payload_xyz_m: np.ndarray | None = None,
             progress: ProgressFn | None = None, springs_source: str | None = None,
             start_xy_yaw: tuple[float, float, float] | None = None,
             imu_mounting_rotvec_rad: np.ndarray | None = None,
             judge_sensors: bool | None = None, split: bool = True,
             learn_ground: bool = True, ground: str = "auto",
             slope_ground: bool = False) -> Estimate:
    """Estimate pose, loaded feet, forces, torques, moves and sensor biases (module docstring).

    ``progress(done, total)`` is called as the statics chunks are solved. ``springs_source``
    names where ``springs`` came from (default: "given" or the default 4 kgf/mm).
    ``judge_sensors``: judge the torque sensors against the model (None: when ``springs`` are
    given; pass False for springs that are themselves the default, as ``swaylab run`` does
    without a calibration): on default springs only a stuck sensor is flagged and the
    estimate says so (:mod:`pipeline.estimate.torque_sensors`).
    ``imu_mounting_rotvec_rad`` (3,): the IMU's mounting in {R} (the springs file's ``[imu]``
    table, what calibration's imu mode fits); without it the tilt part is measured from the
    log's coplanar resting stances (a constant slope of the whole walk goes into it too).
    ``ground``: ``flat`` (the plane of the planted feet is level), ``slope`` (it may be an
    inclined plane, a slope walk, thesis §7.5.4: where the planted feet are coplanar but the
    IMU sees the body tilted beyond its noise, the IMU gives the tilt,
    :mod:`pipeline.estimate.imu_check`; give the IMU's mounting with it) or ``auto`` (a slope
    where the log shows one: the mounting given and the whole walk tilted,
    :mod:`pipeline.estimate.terrain`); ``slope_ground=True`` is ``ground="slope"``. Each
    walk's ``terrain`` (``Estimate.segments``) says what was found and why.
    ``start_xy_yaw``: x, y (m) and heading (rad) of the body at the first sample, before sag
    (for a log estimated window by window; default x = y = 0 and the IMU's heading).
    A log that holds several walks with the robot moved between them
    (:mod:`pipeline.estimate.segments`) is estimated walk by walk (``split``; each with its
    own {W}) and the results joined; ``Estimate.segments`` lists them.
    ``learn_ground``: fit every footfall's stiffness (:mod:`pipeline.estimate.stiffness`, a
    whole-walk least-squares fit, most of the cost of a short window); False leaves every
    footfall's k unknown (``swaylab watch``'s sliding window, which needs only the torques).
    Raises JointMismatchError (another robot's joints), TelemetryValueError (too short),
    EstimateOptionError (a ``ground`` outside :data:`~pipeline.estimate.terrain.GROUND_OPTIONS`).
    """
    options = Options(springs=springs, springs_source=springs_source, payload_kg=payload_kg,
                      payload_xyz_m=payload_xyz_m, judge_sensors=judge_sensors,
                      imu_mounting_rotvec_rad=imu_mounting_rotvec_rad,
                      learn_ground=learn_ground, ground="slope" if slope_ground else ground)
    return estimate_prepared(prepare_estimate(telemetry, robot, options,
                                              start_xy_yaw=start_xy_yaw, split=split), progress)


@threadpool_limits.wrap(limits=BLAS_THREADS, user_api="blas")
def estimate_prepared(prep: Prepared, progress: ProgressFn | None = None) -> Estimate:
    """Steps 5-8 (module docstring) on :func:`~pipeline.estimate.prepare.prepare_estimate`'s
    steps 1-4: the Estimate :func:`estimate` returns for the same inputs."""
    if prep.parts:
        return _by_segments(prep, progress)
    assert prep.prefix is not None and prep.springs is not None
    telemetry, robot, cols, t, springs = (prep.telemetry, prep.robot, prep.cols, prep.t,
                                          prep.springs)
    source, judge, warnings = prep.source, prep.judge, list(prep.warnings)
    ground, learn_ground = prep.options.ground, prep.options.learn_ground
    payload_xyz_m = prep.options.payload_xyz_m
    t_rel = t - t[0]
    pp = pose_pass(prep.prefix, t, robot, springs, progress, ground=ground)
    geo, grd, sup, kp, st, chk = (pp.geometry, pp.ground, pp.support, pp.pose, pp.statics,
                                  pp.imu_check)
    q, lim = geo.q, geo.noise.thresholds
    warnings += pp.warnings
    valid = chk.valid
    still = _still_mask(t_rel, geo.q_raw, pp.imu.gyro_rad_s if pp.imu.has_imu else None,
                        lim.still_span_rad, valid)
    sen = _judged_sensors(telemetry, cols, robot, st.tau, still, valid, st.in_contact, judge)
    warnings += sen.warnings
    spans = find_moves(t, geo.motion, grd.off, sup.clearance_m, geo.centres, lim)
    stiff = (_ground_stiffness(pp, spans, t, robot, springs, st.forces, source) if learn_ground
             else not_learned(grd, springs))
    warnings += stiff.warnings
    slips = find_slips(t, level_positions(kp.tilt, geo.centres), grd, geo.motion.moving,
                       sup.ok, float(kp.odometry.yaw_rad[0]), lim)
    warnings += [f"slip: foot {s.leg} slid {1000 * s.distance_m:.0f} mm while loaded at "
                 f"t = {s.t_start - t[0]:.1f} s" for s in slips]
    moves, steps = summarise(spans, t, robot.joint_names, st.max_ratio, st.critical,
                             sen.max_ratio, sen.critical, st.contact_presag_m, chk.base_pose)
    first = int(np.flatnonzero(valid)[0]) if valid.any() else 0
    whole = EstimatedSegment(index=0, t_start=float(t[0]), t_end=float(t[-1]),
                             reason="start of the log", first_step=1, n_steps=len(steps),
                             initial_contacts_world_m=st.contact_presag_m[first].tolist(),
                             terrain=terrain_record(st.contact_presag_m, sup.support,
                                                    sup.ok & valid, sup.residual_m,
                                                    lim.plane_tol_m, chk.sloped, chk.ground))
    if not steps:
        warnings.append(describe((whole,)))
    return Estimate(
        t=t, base_pose=chk.base_pose, base_pose_presag=kp.pose_presag, q=q, forces=st.forces,
        forces_pinv=st.forces_pinv,
        in_contact=st.in_contact, lift_m=kp.lift_m, tau=st.tau, tau_ratio=st.tau_ratio,
        max_tau_ratio=st.max_ratio, critical_joint=st.critical,
        tau_measured=sen.tau_measured_nm, tau_ratio_measured=sen.ratio,
        max_tau_ratio_measured=sen.max_ratio, effort_bias=sen.check.bias_nm,
        effort_bias_sigma=sen.check.sigma_nm, valid=valid,
        tilt_disagreement_rad=chk.tilt_disagreement_rad,
        tilt_flagged=chk.tilt_flagged, still=still, joint_names=tuple(robot.joint_names),
        moves=moves, steps=steps, initial_contacts_world_m=st.contact_presag_m[first].copy(),
        springs=springs, springs_source=source, payload_kg=float(robot.payload_kg),
        robot=robot_identity(robot),
        payload_xyz_m=None if payload_xyz_m is None else np.asarray(payload_xyz_m, float),
        flagged_sensors=sen.check.flagged, sensors_judged=sen.check.judged, warnings=warnings,
        ingest=telemetry.metadata.to_dict(),
        attitude_source="kinematics+imu" if pp.imu.has_imu else "kinematics only",
        attitude_from_imu=chk.from_imu,
        yaw_drift_rad_s=chk.yaw_drift_rad_s,
        noise={**geo.noise.to_dict(tuple(robot.joint_names)),
               "gaps": [{"topic": g.topic, "start_s": g.start_s, "end_s": g.end_s}
                        for g in telemetry.metadata.gaps]},
        imu_mounting=pp.imu.mounting,
        footfalls=with_stiffness(footfall_records(grd, t, _plant_ends(moves)), grd, stiff, t,
                                 st.contact_presag_m),
        segments=(whole,), slips=slips,
    )


def _by_segments(prep: Prepared, progress: ProgressFn | None) -> Estimate:
    """Each walk of the log estimated on its own, joined: per-sample arrays end to end,
    moves and steps renumbered, one torque-sensor bias over all (the sensors are the same),
    footfalls' steps offset, every walk's warnings prefixed with its number."""
    telemetry, robot, bounds = prep.telemetry, prep.robot, prep.bounds
    edges = prep.edges()
    n = edges[-1]
    parts: list[Estimate] = []
    segs: list[EstimatedSegment] = []
    warnings = list(telemetry.metadata.warnings)
    offset = 0
    for k, (part, b) in enumerate(zip(prep.parts, edges[1:], strict=True)):
        est = estimate_prepared(part)
        parts.append(est)
        bd = bounds[k - 1] if k else None
        segs.append(EstimatedSegment(
            index=k, t_start=float(est.t[0]), t_end=float(est.t[-1]),
            reason="start of the log" if bd is None else bd.reason, first_step=offset + 1,
            n_steps=len(est.steps), joint_jump_deg=None if bd is None else bd.joint_jump_deg,
            heading_jump_deg=None if bd is None else bd.heading_jump_deg,
            gap_s=None if bd is None else bd.gap_s,
            initial_contacts_world_m=est.segments[0].initial_contacts_world_m,
            terrain=est.segments[0].terrain))
        warnings += [f"walk {k + 1}: {w}" for w in est.warnings
                     if w not in telemetry.metadata.warnings]
        offset += len(est.steps)
        if progress is not None:
            progress(b, n)
    cat: dict[str, Any] = {name: np.concatenate([getattr(e, name) for e in parts])
           for name in ("t", "base_pose", "base_pose_presag", "q", "forces", "forces_pinv",
                        "in_contact", "lift_m", "tau", "tau_ratio", "max_tau_ratio",
                        "critical_joint", "valid", "tilt_disagreement_rad", "tilt_flagged",
                        "still", "attitude_from_imu")}
    sen = _judged_sensors(telemetry, prep.cols, robot, cat["tau"],
                          cat["still"], cat["valid"], cat["in_contact"], parts[0].sensors_judged)
    moves, steps = renumbered([m for e in parts for m in e.moves],
                              [s for e in parts for s in e.steps])
    moves, steps = with_measured_peaks(moves, steps, cat["t"], sen.max_ratio, sen.critical,
                                       tuple(robot.joint_names))
    footfalls = tuple(dataclasses.replace(f, step=f.step + g.first_step - 1 if f.step else 0)
                      for e, g in zip(parts, segs, strict=True) for f in e.footfalls)
    slips = tuple(s for e in parts for s in e.slips)
    warnings += sen.warnings
    warnings.append(describe(segs) + "; each walk is estimated on its own")
    first = parts[0]
    drifts = [e.yaw_drift_rad_s for e in parts if e.yaw_drift_rad_s is not None]
    return dataclasses.replace(
        first, **cat, tau_measured=sen.tau_measured_nm, tau_ratio_measured=sen.ratio,
        max_tau_ratio_measured=sen.max_ratio, effort_bias=sen.check.bias_nm,
        effort_bias_sigma=sen.check.sigma_nm, moves=moves, steps=steps,
        flagged_sensors=sen.check.flagged, sensors_judged=sen.check.judged, warnings=warnings,
        ingest=telemetry.metadata.to_dict(), footfalls=footfalls, segments=tuple(segs),
        slips=slips,
        yaw_drift_rad_s=float(np.mean(drifts)) if drifts else None)
