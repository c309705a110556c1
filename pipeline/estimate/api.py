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
6. ``attitude``: IMU + gyro Kalman filter / RTS smoother (filterpy) -> tilt disagreement,
   yaw drift; it carries the attitude where the kinematics cannot (no support plane, or
   planted feet that are not coplanar: the statics are then solved again with the IMU's
   tilt, the sag rotation taken off);
7. ``still`` + ``torque_sensors``: bias from the still periods (joints and body at rest
   for at least 1 s), flagged sensors, measured torque;
8. ``moves``: lift / swing / plant / shift and steps with their peak torque ratios.
A log holding several walks (``segments``) is estimated walk by walk and joined.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.estimate.attitude import (
    body_imu,
    smooth_attitude,
    tilt_angle_between,
    tilt_mounting,
)
from pipeline.estimate.container import Estimate, EstimatedSegment
from pipeline.estimate.errors import JointMismatchError, TelemetryValueError
from pipeline.estimate.ground import (
    flattened,
    footfall_records,
)
from pipeline.estimate.kinematic_pose import kinematic_pose
from pipeline.estimate.motion import foot_motion
from pipeline.estimate.moves import find_moves, renumbered, summarise, with_measured_peaks
from pipeline.estimate.noise import gap_mask, measure_noise
from pipeline.estimate.segments import Boundary, describe, find_boundaries, telemetry_rows
from pipeline.estimate.smoothing import smooth
from pipeline.estimate.stance import ground_and_support
from pipeline.estimate.statics_pass import StaticsPass, replace_rows, solve_statics
from pipeline.estimate.still import still_periods
from pipeline.estimate.support import fit_plane, hovering_feet
from pipeline.estimate.torque_sensors import DEFAULT_SPRINGS_WARNING, check_sensors
from pipeline.ingest.telemetry import Telemetry
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.statics.springs import Springs
from pipeline.statics.torques import critical_joint, torque_ratios

DEFAULT_SPRINGS_SOURCE = "default 4 kgf/mm"
MIN_SAMPLES = 8
TILT_FLAG_FACTOR = 4.5
"""Tilt disagreement flagged beyond this many (Rayleigh-equivalent) sigmas of its own scatter
(and of the smoother's own tilt sigma)."""
TILT_FLOOR_RAD = float(np.radians(0.03))
"""...and never below 0.03 deg (1.6 mm over a 3 m support: the IMU's own accuracy class).
Planted wheel centres further than the log's ``Thresholds.plane_tol_m`` from their plane:
the ground is not flat there (:mod:`pipeline.estimate.noise`)."""
MOUNT_MIN_ROWS = 25
"""Samples of a coplanar, resting support needed to measure the IMU's tilt mounting."""

ProgressFn = Callable[[int, int], None]


def robot_joint_columns(telemetry: Telemetry, robot: Robot) -> np.ndarray:
    """(J,) column of each robot joint in the telemetry; JointMismatchError naming the
    missing joints (a log of another robot)."""
    where = {name: i for i, name in enumerate(telemetry.joint_names)}
    missing = [n for n in robot.joint_names if n not in where]
    if missing:
        shown = ", ".join(missing[:8]) + (f" and {len(missing) - 8} more" if len(missing) > 8
                                          else "")
        raise JointMismatchError(
            f"the telemetry from {telemetry.metadata.source} lacks {len(missing)} of the "
            f"{robot.name} joints: {shown}; it has {list(telemetry.joint_names)[:6]}...; "
            "pass the matching robot model or remap the joint names"
        )
    return np.array([where[n] for n in robot.joint_names])


def _yaw0(quat: np.ndarray, t_rel: np.ndarray) -> float:
    """Initial heading from the IMU attitude (N, 4) (median over the first 0.5 s), else 0."""
    have = np.isfinite(quat).all(axis=1) & (t_rel <= t_rel[0] + 0.5)
    if not have.any():
        return 0.0
    yaw = Rotation.from_quat(quat[have]).as_euler("ZYX")[:, 0]
    return float(np.angle(np.mean(np.exp(1j * yaw))))


def fill_gaps(t_s: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(N, K) ``x`` with NaN entries linearly interpolated in time per column (a column with
    no finite value becomes 0); the caller keeps its own mask of what was missing."""
    out = np.array(x, dtype=float)
    bad = ~np.isfinite(out)
    for j in np.flatnonzero(bad.any(axis=0)):  # one pass per damaged column, not per sample
        good = ~bad[:, j]
        out[:, j] = np.interp(t_s, t_s[good], out[good, j]) if good.any() else 0.0
    return out


def _imu_up_body(quat: np.ndarray) -> np.ndarray:
    """(N, 3) world up in {R} from the IMU attitude (N, 4) (NaN where there is none)."""
    out = np.full((len(quat), 3), np.nan)
    have = np.isfinite(quat).all(axis=1)
    if have.any():
        out[have] = Rotation.from_quat(quat[have]).inv().apply([0.0, 0.0, 1.0])
    return out


def _imu_readings(telemetry: Telemetry, t: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The IMU attitude (N, 4) and gyro (N, 3) on the joint clock with NaN inside the IMU's
    stamp gaps (ingest interpolates across them: no reading)."""
    quat = np.array(telemetry.imu_quat_xyzw, dtype=float)
    gyro = np.array(telemetry.gyro, dtype=float)
    meta = telemetry.metadata
    topic = meta.topics.get("imu")
    gaps = [(g.start_s, g.end_s) for g in meta.gaps if g.topic == topic]
    inside = gap_mask(t, gaps, meta.imu_clock_offset_s or 0.0)
    quat[inside] = np.nan
    gyro[inside] = np.nan
    return quat, gyro


def _measured_ratios(tau_measured: np.ndarray, robot: Robot, loaded: np.ndarray,
                     valid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ratio = torque_ratios(tau_measured, robot.tau_max_nm)
    crit = critical_joint(np.where(np.isfinite(ratio), ratio, -np.inf), loaded,
                          robot.joints_per_leg)
    ok = valid & np.isfinite(crit.max_ratio)
    return ratio, np.where(ok, crit.max_ratio, np.nan), np.where(ok, crit.joint_index, -1)


def _imu_tilt_resolve(robot: Robot, pose_presag: np.ndarray, pose_sagged: np.ndarray,
                      imu_quat: np.ndarray, rows: np.ndarray, q: np.ndarray, lift_m: np.ndarray,
                      springs: Springs, support: np.ndarray, centres: np.ndarray,
                      com_body: np.ndarray) -> StaticsPass:
    """Statics of ``rows`` with the pre-sag tilt taken from the IMU: the smoothed IMU attitude
    is of the sagged body, so the sag rotation S found with the kinematic tilt is taken off,
    R_pre = S^-1 R_imu, keeping the odometry's heading and the body's x, y, z."""
    pre = Rotation.from_quat(pose_presag[rows, 3:])
    sag = Rotation.from_quat(pose_sagged[rows, 3:]) * pre.inv()
    euler = (sag.inv() * Rotation.from_quat(imu_quat[rows])).as_euler("ZYX")
    euler[:, 0] = pre.as_euler("ZYX")[:, 0]
    pose = pose_presag[rows].copy()
    pose[:, 3:] = Rotation.from_euler("ZYX", euler).as_quat()
    return solve_statics(robot, pose, q[rows], lift_m[rows], springs,
                         np.ones(rows.size, dtype=bool), support[rows], centres[rows],
                         com_body[rows])


def estimate(telemetry: Telemetry, robot: Robot, *, springs: Springs | None = None,
             payload_kg: float = 0.0, payload_xyz_m: np.ndarray | None = None,
             progress: ProgressFn | None = None, springs_source: str | None = None,
             start_xy_yaw: tuple[float, float, float] | None = None,
             imu_mounting_rotvec_rad: np.ndarray | None = None,
             judge_sensors: bool | None = None, split: bool = True) -> Estimate:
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
    ``start_xy_yaw``: x, y (m) and heading (rad) of the body at the first sample, before sag
    (for a log estimated window by window; default x = y = 0 and the IMU's heading).
    A log that holds several walks with the robot moved between them
    (:mod:`pipeline.estimate.segments`) is estimated walk by walk (``split``; each with its
    own {W}) and the results joined; ``Estimate.segments`` lists them.
    Raises JointMismatchError (another robot's joints), TelemetryValueError (too short).
    """
    cols = robot_joint_columns(telemetry, robot)
    n = len(telemetry)
    if n < MIN_SAMPLES:
        raise TelemetryValueError(
            f"the telemetry from {telemetry.metadata.source} has {n} joint-state samples; "
            f"estimation needs at least {MIN_SAMPLES}")
    t = np.asarray(telemetry.t, dtype=float)
    if not np.all(np.diff(t) > 0):
        raise TelemetryValueError(f"joint-state times of {telemetry.metadata.source} are not "
                                  "strictly increasing; ingest the log with swaylab ingest")
    bounds = find_boundaries(t, np.asarray(telemetry.q, dtype=float)[:, cols],
                             telemetry.imu_quat_xyzw) if split else []
    if bounds:
        return _by_segments(telemetry, robot, bounds, progress, springs=springs,
                            payload_kg=payload_kg, payload_xyz_m=payload_xyz_m,
                            springs_source=springs_source,
                            imu_mounting_rotvec_rad=imu_mounting_rotvec_rad,
                            judge_sensors=judge_sensors)
    if payload_kg or payload_xyz_m is not None:
        robot = robot.with_payload(payload_kg or robot.payload_kg,
                                   None if payload_xyz_m is None else np.asarray(payload_xyz_m))
    judge = (springs is not None) if judge_sensors is None else judge_sensors
    if springs is None:
        springs = Springs.uniform(robot.n_legs)
        source = DEFAULT_SPRINGS_SOURCE
    else:
        source = springs_source or "given"
    warnings = list(telemetry.metadata.warnings)
    if not judge:
        warnings.append(DEFAULT_SPRINGS_WARNING)
    t_rel = t - t[0]
    q_raw = np.asarray(telemetry.q, dtype=float)[:, cols]
    resolvable = np.isfinite(q_raw).reshape(n, robot.n_legs, -1).all(axis=2)
    imu_quat, gyro = _imu_readings(telemetry, t)
    noise = measure_noise(t_rel, q_raw, robot, gyro)
    lim = noise.thresholds
    q = smooth(t_rel, fill_gaps(t_rel, q_raw))
    effort = np.asarray(telemetry.effort, dtype=float)[:, cols]
    identity = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    body = leg_kinematics(robot, identity, q, jacobians=False, gravity=False)
    centres, com_body = body.foot_world_m, body.com_world_m
    motion = foot_motion(t_rel, centres, lim)
    has_imu = bool(np.isfinite(imu_quat).all(axis=1).sum() >= 10)
    mounting: dict[str, object] = {"rotvec_rad": None, "source": "none"}
    if has_imu and imu_mounting_rotvec_rad is not None:
        mount = np.asarray(imu_mounting_rotvec_rad, dtype=float)
        imu_quat, gyro = body_imu(imu_quat, gyro, mount)
        mounting = {"rotvec_rad": mount.tolist(), "source": "given"}
    elif has_imu:  # first guess from resting coplanar stances (refined after the statics)
        coef, ok6 = fit_plane(centres, np.ones(centres.shape[:2], dtype=bool))
        a6, b6 = coef[:, 0], coef[:, 1]
        normal6 = np.stack([-a6, -b6, np.ones(n)], axis=1)
        flat6 = np.abs(centres[..., 2] - a6[:, None] * centres[..., 0] - b6[:, None]
                       * centres[..., 1] - coef[:, 2:3]).max(axis=1) <= lim.plane_tol_m
        rows6 = ok6 & flat6 & ~motion.moving.any(axis=1) & np.isfinite(imu_quat).all(axis=1)
        if rows6.sum() >= MOUNT_MIN_ROWS:
            mount, _ = tilt_mounting(_imu_up_body(imu_quat[rows6]), normal6[rows6])
            imu_quat, gyro = body_imu(imu_quat, gyro, mount)
            mounting = {"rotvec_rad": mount.tolist(), "source": "log"}
    yaw0 = _yaw0(imu_quat, t_rel) if start_xy_yaw is None else float(start_xy_yaw[2])
    grd, sup = ground_and_support(t, centres, com_body, motion, resolvable,
                                  imu_quat, robot, q, springs, yaw0)
    flat = flattened(centres, grd.ground_m, sup.normal_body)
    for when, feet in (("begins", grd.in_air_at_start), ("ends", grd.off[-1] & resolvable[-1])):
        if feet.any():
            legs = ", ".join(str(k + 1) for k in np.flatnonzero(feet))
            warnings.append(f"the log {when} with foot {legs} in the air (mid-move): its "
                            f"{'lift' if when == 'begins' else 'plant'} is not in the log")
    off = grd.off
    for leg, a, b, h in hovering_feet(t, off, sup.clearance_m, motion.moving, lim):
        warnings.append(
            f"foot {leg} rests {1000 * h:.1f} mm above its ground from "
            f"t = {a - t[0]:.1f} to {b - t[0]:.1f} s: taken as in the air")
    if start_xy_yaw is None:
        kp = kinematic_pose(flat, sup, robot.wheel_radius_m, yaw0)
    else:
        kp = kinematic_pose(flat, sup, robot.wheel_radius_m, float(start_xy_yaw[2]),
                            np.array(start_xy_yaw[:2], dtype=float))
    st = solve_statics(robot, kp.pose_presag, q, kp.lift_m, springs,
                       sup.ok & resolvable.all(axis=1), sup.support, centres, com_body,
                       progress)
    valid = st.converged
    base_pose = st.base_pose.copy()
    tilt_dis = np.full(n, np.nan)
    tilt_flag = np.zeros(n, dtype=bool)
    from_imu = np.zeros(n, dtype=bool)
    yaw_drift = None
    if has_imu and mounting["source"] == "log":  # refine on the sagged, coplanar stances
        rest = (valid & (sup.residual_m <= lim.plane_tol_m) & (sup.support.sum(axis=1) >= 4)
                & ~motion.moving.any(axis=1) & np.isfinite(imu_quat).all(axis=1))
        if rest.sum() >= MOUNT_MIN_ROWS:
            up_sag = Rotation.from_quat(base_pose[rest, 3:]).inv().apply([0.0, 0.0, 1.0])
            extra, sigma = tilt_mounting(_imu_up_body(imu_quat[rest]), up_sag)
            imu_quat, gyro = body_imu(imu_quat, gyro, extra)
            total = Rotation.from_rotvec(extra) * Rotation.from_rotvec(
                np.asarray(mounting["rotvec_rad"], dtype=float))
            mounting = {"rotvec_rad": total.as_rotvec().tolist(), "source": "log",
                        "sigma_rad": sigma, "samples": int(rest.sum())}
    if has_imu:
        kin_yaw = Rotation.from_quat(base_pose[:, 3:]).as_euler("ZYX")[:, 0]
        att = smooth_attitude(t_rel, imu_quat, gyro, np.where(valid, kin_yaw, np.nan))
        if att is not None:
            imu_q = att.quaternions()
            tilt_dis = np.where(valid, tilt_angle_between(base_pose[:, 3:], imu_q), np.nan)
            if valid.any():
                med = float(np.nanmedian(tilt_dis))
                thr = np.maximum(max(TILT_FLAG_FACTOR * med / 1.1774, TILT_FLOOR_RAD),
                                 TILT_FLAG_FACTOR * att.tilt_sigma_rad)
                tilt_flag = valid & (tilt_dis > thr)
            read = np.isfinite(imu_quat).all(axis=1)  # no IMU tilt from inside an IMU gap
            uneven = np.flatnonzero(valid & read & (sup.residual_m > lim.plane_tol_m))
            if uneven.size:  # the planted feet are not coplanar: the IMU gives the tilt
                imu_tilted = _imu_tilt_resolve(robot, kp.pose_presag, st.base_pose, imu_q,
                                               uneven, q, kp.lift_m, springs, sup.support,
                                               centres, com_body)
                replace_rows(st, uneven, imu_tilted)
                from_imu[uneven] = imu_tilted.converged
                valid = st.converged
                base_pose = st.base_pose.copy()
                tilt_dis = np.where(valid, tilt_angle_between(base_pose[:, 3:], imu_q), np.nan)
                tilt_flag &= valid & ~from_imu
                warnings.append(
                    f"the planted feet are not coplanar (by up to "
                    f"{1000 * float(sup.residual_m[uneven].max()):.1f} mm) at {uneven.size} "
                    "samples: uneven ground; the body tilt there is the IMU's (sag removed)")
            base_pose[~valid, 3:] = imu_q[~valid]  # the IMU carries the attitude there
            no_reading = ~np.isfinite(imu_quat).all(axis=1)  # an IMU gap: nothing to compare
            tilt_dis[no_reading] = np.nan
            tilt_flag &= ~no_reading
            yaw_drift = float(att.gyro_bias_rad_s[2])
            if tilt_flag.any():
                warnings.append(
                    f"kinematic and IMU tilt disagree beyond their noise at {int(tilt_flag.sum())}"
                    f" samples (max {np.degrees(np.nanmax(tilt_dis)):.3f} deg): uneven ground, "
                    "a slipping foot or an IMU fault there")
    else:
        warnings.append("no IMU attitude in the log: pose from kinematics only "
                        "(no tilt cross-check, no yaw-drift estimate)")
    if (~valid).any():
        warnings.append(
            f"{int((~valid).sum())} of {n} samples are not valid ({int((~sup.ok).sum())} with "
            f"fewer than three feet resolved on a support plane, "
            f"{int((~resolvable.all(axis=1)).sum())} with a foot whose joint angles are "
            f"unknown, {int(st.tipping.sum())} with "
            "the centre of mass outside the support polygon: the robot would tip; others "
            "without a statically stable spring-mass solution): forces and torques are NaN "
            "there and `valid` is False")
    periods = still_periods(t_rel, np.asarray(telemetry.q, dtype=float)[:, cols],
                            gyro if has_imu else None, q_span_rad=lim.still_span_rad)
    still = np.zeros(n, dtype=bool)
    for p in periods:
        still[p.start_index:p.end_index] = True
    still &= valid
    sensors = check_sensors(effort, st.tau, still, valid, robot.tau_max_nm, robot.joint_names,
                            judge=judge)
    for f in sensors.flagged:
        warnings.append(f"torque sensor {f['joint']} looks {f['reason']}: its effort does not "
                        "follow the model's torque within its noise; check the sensor")
    assert sensors.tau_measured_nm is not None
    ratio_m, max_m, crit_m = _measured_ratios(sensors.tau_measured_nm, robot, st.in_contact, valid)
    spans = find_moves(t, motion, off, sup.clearance_m, centres, lim)
    moves, steps = summarise(spans, t, robot.joint_names, st.max_ratio, st.critical, max_m,
                             crit_m, st.contact_presag_m, base_pose)
    first = int(np.flatnonzero(valid)[0]) if valid.any() else 0
    whole = EstimatedSegment(index=0, t_start=float(t[0]), t_end=float(t[-1]),
                             reason="start of the log", first_step=1, n_steps=len(steps),
                             initial_contacts_world_m=st.contact_presag_m[first].tolist())
    if not steps:
        warnings.append(describe((whole,)))
    plants: dict[int, list[tuple[float, int]]] = {}
    for m in moves:
        if m.kind == "plant":
            plants.setdefault(m.leg, []).append((m.t_end, m.step))
    return Estimate(
        t=t, base_pose=base_pose, base_pose_presag=kp.pose_presag, q=q, forces=st.forces,
        forces_pinv=st.forces_pinv,
        in_contact=st.in_contact, lift_m=kp.lift_m, tau=st.tau, tau_ratio=st.tau_ratio,
        max_tau_ratio=st.max_ratio, critical_joint=st.critical,
        tau_measured=sensors.tau_measured_nm, tau_ratio_measured=ratio_m,
        max_tau_ratio_measured=max_m, effort_bias=sensors.bias_nm,
        effort_bias_sigma=sensors.sigma_nm, valid=valid, tilt_disagreement_rad=tilt_dis,
        tilt_flagged=tilt_flag, still=still, joint_names=tuple(robot.joint_names),
        moves=moves, steps=steps, initial_contacts_world_m=st.contact_presag_m[first].copy(),
        springs=springs, springs_source=source, payload_kg=float(robot.payload_kg),
        payload_xyz_m=None if payload_xyz_m is None else np.asarray(payload_xyz_m, float),
        flagged_sensors=sensors.flagged, sensors_judged=sensors.judged, warnings=warnings,
        ingest=telemetry.metadata.to_dict(),
        attitude_source="kinematics+imu" if has_imu else "kinematics only",
        attitude_from_imu=from_imu,
        yaw_drift_rad_s=yaw_drift,
        noise={**noise.to_dict(tuple(robot.joint_names)),
               "gaps": [{"topic": g.topic, "start_s": g.start_s, "end_s": g.end_s}
                        for g in telemetry.metadata.gaps]},
        imu_mounting=mounting,
        footfalls=footfall_records(grd, t, plants),
        segments=(whole,),
    )


def _by_segments(telemetry: Telemetry, robot: Robot, bounds: list[Boundary],
                 progress: ProgressFn | None, **kw: Any) -> Estimate:
    """Each walk of the log estimated on its own, joined: per-sample arrays end to end,
    moves and steps renumbered, one torque-sensor bias over all (the sensors are the same),
    footfalls' steps offset, every walk's warnings prefixed with its number."""
    n = len(telemetry)
    edges = [0, *(b.index for b in bounds), n]
    parts: list[Estimate] = []
    segs: list[EstimatedSegment] = []
    warnings = list(telemetry.metadata.warnings)
    offset = 0
    for k, (a, b) in enumerate(itertools.pairwise(edges)):
        est = estimate(telemetry_rows(telemetry, a, b), robot, split=False, **kw)
        parts.append(est)
        bd = bounds[k - 1] if k else None
        segs.append(EstimatedSegment(
            index=k, t_start=float(est.t[0]), t_end=float(est.t[-1]),
            reason="start of the log" if bd is None else bd.reason, first_step=offset + 1,
            n_steps=len(est.steps), joint_jump_deg=None if bd is None else bd.joint_jump_deg,
            heading_jump_deg=None if bd is None else bd.heading_jump_deg,
            gap_s=None if bd is None else bd.gap_s,
            initial_contacts_world_m=est.segments[0].initial_contacts_world_m))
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
    cols = robot_joint_columns(telemetry, robot)
    effort = np.asarray(telemetry.effort, dtype=float)[:, cols]
    judge = parts[0].sensors_judged
    sensors = check_sensors(effort, cat["tau"], cat["still"], cat["valid"], robot.tau_max_nm,
                            robot.joint_names, judge=judge)
    assert sensors.tau_measured_nm is not None
    ratio_m, max_m, crit_m = _measured_ratios(sensors.tau_measured_nm, robot,
                                              cat["in_contact"], cat["valid"])
    moves, steps = renumbered([m for e in parts for m in e.moves],
                              [s for e in parts for s in e.steps])
    moves, steps = with_measured_peaks(moves, steps, cat["t"], max_m, crit_m,
                                       tuple(robot.joint_names))
    footfalls = tuple(dataclasses.replace(f, step=f.step + g.first_step - 1 if f.step else 0)
                      for e, g in zip(parts, segs, strict=True) for f in e.footfalls)
    for f in sensors.flagged:
        warnings.append(f"torque sensor {f['joint']} looks {f['reason']}: its effort does not "
                        "follow the model's torque within its noise; check the sensor")
    warnings.append(describe(segs) + "; each walk is estimated on its own")
    first = parts[0]
    drifts = [e.yaw_drift_rad_s for e in parts if e.yaw_drift_rad_s is not None]
    return dataclasses.replace(
        first, **cat, tau_measured=sensors.tau_measured_nm, tau_ratio_measured=ratio_m,
        max_tau_ratio_measured=max_m, effort_bias=sensors.bias_nm,
        effort_bias_sigma=sensors.sigma_nm, moves=moves, steps=steps,
        flagged_sensors=sensors.flagged, sensors_judged=sensors.judged, warnings=warnings,
        ingest=telemetry.metadata.to_dict(), footfalls=footfalls, segments=tuple(segs),
        yaw_drift_rad_s=float(np.mean(drifts)) if drifts else None)
