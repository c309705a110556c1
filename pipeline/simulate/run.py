"""The simulator: a gait plan + true springs -> sensor streams and their ground truth.

In: a :class:`~pipeline.robot.model.Robot` (with its payload), a
:class:`~pipeline.gait.skeleton.GaitPlan` (reference, sway, or the calibration routine of
:mod:`pipeline.simulate.calibration_routine`), true :class:`~pipeline.statics.springs.Springs`
and a :class:`~pipeline.simulate.config.SimulationConfig`.
Out: a :class:`Simulation`: :class:`~pipeline.logio.streams.SensorStreams` ready for
:func:`pipeline.logio.write.write_log`, the :class:`~pipeline.simulate.truth.Truth` and the
sidecar metadata.

Per sample (quasi-static; thesis ch. 2): the commanded body pose and contact targets of the
executed plan -> joint angles q by IK (:mod:`pipeline.simulate.trajectory`) -> commanded
contact points p and centre of mass c (forward kinematics) -> the spring-mass solution
(:func:`pipeline.statics.compliant.solve_compliant`, lift heights h = contact height above the
ground under the foot: z = 0, or the footfall's own height on uneven ground, see
:mod:`pipeline.simulate.trajectory`) -> the truth pose after sag (``apply_sag``) -> truth torques
tau = tau_grav - J^T F evaluated at the truth pose with the solution's forces -> sensors
(:mod:`pipeline.simulate.sensors`) on their clocks (:mod:`pipeline.simulate.timing`).
The joints are rigid (q is the same before and after sag); all compliance is in the tires.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from calibration.rig import is_athlete
from pipeline import __version__
from pipeline.errors import StaticsError
from pipeline.estimate.imu_mounting import imu_placement_base
from pipeline.fileio.springs_file import springs_to_json
from pipeline.gait.skeleton import GaitPlan
from pipeline.logio.streams import ImuStream, JointStateStream, RangeStream, SensorStreams
from pipeline.logio.topics import CORNER_HEIGHTS_TOPIC, DEFAULT_TOPICS, TIRE_COMPRESSION_TOPIC
from pipeline.robot.identity import robot_identity
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.simulate import sensors, timing
from pipeline.simulate.calibration_routine import CALIBRATION_KIND
from pipeline.simulate.config import SimulationConfig
from pipeline.simulate.errors import PlanExecutionError, SimulationConfigError
from pipeline.simulate.slip import slip_offsets, slip_truth
from pipeline.simulate.soft_ground import (
    footfall_stiffness_truth,
    patch_factors,
    solve_on_patches,
)
from pipeline.simulate.trajectory import (
    Commanded,
    Schedule,
    branch_switches,
    commanded_state,
    describe_switch,
    schedule_plan,
)
from pipeline.simulate.truth import Truth
from pipeline.statics.compliant import CompliantResult, apply_sag, solve_compliant
from pipeline.statics.springs import Springs
from pipeline.statics.torques import joint_torques, torque_ratios

_GROUND_EPS_M = 1e-9
_STREAMS = ("timing_joint", "timing_imu", "timing_range", "encoders", "torque", "imu",
            "lasers", "tires", "offsets")


@dataclass(frozen=True)
class PhysicsState:
    """Truth of N samples. base_pose_commanded (N, 7); q_rad (N, J); contacts_commanded_m
    (N, L, 3) contact points before sag; lift_m (N, L); com_commanded_m (N, 3);
    compliant: the spring solution (forces, sag, compression, in_contact, residual);
    base_pose (N, 7) after sag; com_world_m (N, 3) after sag; tau_nm (N, J); tau_ratio (N, J);
    move_index (N,) (-1 while still)."""

    base_pose_commanded: np.ndarray
    q_rad: np.ndarray
    contacts_commanded_m: np.ndarray
    lift_m: np.ndarray
    com_commanded_m: np.ndarray
    compliant: CompliantResult
    base_pose: np.ndarray
    com_world_m: np.ndarray
    tau_nm: np.ndarray
    tau_ratio: np.ndarray
    move_index: np.ndarray
    limit_overrun_rad: np.ndarray


def physics(robot: Robot, schedule: Schedule, springs: Springs, t_s: np.ndarray,
            cfg: SimulationConfig | None = None) -> PhysicsState:
    """The spring-mass truth at times ``t_s`` (N,) s since the run start (``cfg``'s soft
    patches and slips applied: :mod:`pipeline.simulate.soft_ground`, :mod:`~.slip`; with its
    ``sag_compensation`` the joints cancel the sag at every sample, :func:`compensated`)."""
    slip_xy = (slip_offsets(schedule, cfg.slips, robot.n_legs, t_s)
               if cfg is not None and cfg.slips else None)
    cmd = commanded_state(robot, schedule, t_s, slip_xy)
    if cfg is not None and cfg.sag_compensation:
        cmd = compensated(robot, cmd, springs, schedule)
    kin = leg_kinematics(robot, cmd.base_pose, cmd.q_rad, jacobians=False, gravity=False)
    above = kin.contact_world_m[..., 2] - cmd.ground_world_m
    lift = np.where(above > _GROUND_EPS_M, above, 0.0)
    try:
        if cfg is not None and cfg.soft_patches:
            sol = solve_on_patches(kin.contact_world_m, kin.com_world_m, robot.weight_n,
                                   springs, lift,
                                   patch_factors(cfg.soft_patches, cmd.contacts_world_m))
        else:
            sol = solve_compliant(kin.contact_world_m, kin.com_world_m, robot.weight_n,
                                  springs, lift)
    except StaticsError as err:
        raise PlanExecutionError(f"the spring-mass model has no solution: {err}") from err
    pose = apply_sag(cmd.base_pose, kin.com_world_m, sol.sag_translation_m, sol.sag_rotvec_rad)
    kin_true = leg_kinematics(robot, pose, cmd.q_rad)
    assert kin_true.jacobian is not None and kin_true.gravity_torque_nm is not None
    tau = joint_torques(kin_true.gravity_torque_nm, kin_true.jacobian, sol.forces_world_n)
    return PhysicsState(
        base_pose_commanded=cmd.base_pose, q_rad=cmd.q_rad,
        contacts_commanded_m=kin.contact_world_m, lift_m=lift,
        com_commanded_m=kin.com_world_m, compliant=sol, base_pose=pose,
        com_world_m=kin_true.com_world_m, tau_nm=tau,
        tau_ratio=torque_ratios(tau, robot.tau_max_nm), move_index=cmd.move_index,
        limit_overrun_rad=cmd.limit_overrun_rad,
    )


def compensated(robot: Robot, cmd: Commanded, springs: Springs, schedule: Schedule
                ) -> Commanded:
    """The sag-compensating controller (thesis §7.4): the commanded pose of every sample
    replaced by the one whose pose after sag is the interpolated plan pose moved by the sag
    of the robot standing at the schedule's start (:mod:`pipeline.gait.sagcomp`), its joints
    by the IK of the same contact targets (:func:`pipeline.gait.sagcomp.unsag_batch`; tire
    heights from the ground under each foot); during a lift the levelling lags until the
    foot is off the ground (:func:`pipeline.simulate.levelling.lag_levelling`)."""
    from pipeline.errors import UnreachableError
    from pipeline.gait.sagcomp import standing_sag_m, unsag_batch
    from pipeline.simulate.levelling import lag_levelling

    kin = leg_kinematics(robot, cmd.base_pose, cmd.q_rad, jacobians=False, gravity=False)
    above = kin.contact_world_m[..., 2] - cmd.ground_world_m
    lift = np.where(above > _GROUND_EPS_M, above, 0.0)
    try:
        target = cmd.base_pose.copy()
        target[:, :3] += standing_sag_m(robot, schedule.initial, springs)
        pose, q, _ = unsag_batch(robot, target, cmd.contacts_world_m, lift, cmd.q_rad, springs)
        pose, q = lag_levelling(robot, schedule, springs, cmd.contacts_world_m,
                                cmd.ground_world_m, cmd.move_index, pose, q)
    except (UnreachableError, StaticsError) as err:
        raise PlanExecutionError(f"the sag-compensating gait cannot hold the chassis: {err}"
                                 ) from err
    return dataclasses.replace(cmd, base_pose=pose, q_rad=q)


@dataclass(frozen=True, eq=False)
class Simulation:
    """One simulated run: streams (the log), truth (the sidecar arrays), meta (the sidecar
    JSON without ``format``), physics (truth at the joint-state samples, with the extras:
    commanded pose, sag, compressions), schedule, torque_bias_nm (J,) and the clocks."""

    streams: SensorStreams
    truth: Truth
    meta: dict[str, Any]
    physics: PhysicsState
    schedule: Schedule
    torque_bias_nm: np.ndarray
    joint_clock: timing.Clock
    imu_clock: timing.Clock
    imu_base_pose: np.ndarray


def _rngs(seed: int) -> dict[str, np.random.Generator]:
    """One independent Generator per component (changing one noise level changes no other)."""
    children = np.random.SeedSequence(seed).spawn(len(_STREAMS))
    return {name: np.random.default_rng(s) for name, s in zip(_STREAMS, children, strict=True)}


def _range_streams(robot: Robot, schedule: Schedule, springs: Springs, cfg: SimulationConfig,
                   rng: dict[str, np.random.Generator], corners_base_m: np.ndarray | None
                   ) -> tuple[RangeStream, ...]:
    """Corner heights (one laser per leg at ``corners_base_m`` (L, 3) in {R}, default
    :func:`~pipeline.simulate.sensors.corner_points_base_m`) and foot compressions (one per
    leg) while the robot holds still."""
    windows = schedule.still_windows()
    clock, sensor = timing.range_clock(windows, cfg, robot.n_legs, rng["timing_range"])
    if len(clock) == 0:
        return ()
    state = physics(robot, schedule, springs, clock.t_s, cfg)
    stamps = clock.header_stamp_ns
    if cfg.range_shared_stamp:  # one device, one stamp per round of n_legs readings
        stamps = np.repeat(stamps[::robot.n_legs], robot.n_legs)
    rows = np.arange(len(clock))
    heights = sensors.corner_heights(robot, state.base_pose, corners_base_m)[rows, sensor]
    comp = np.maximum(state.compliant.compression_m[rows, sensor], 0.0)
    streams = []
    for topic, prefix, true, sigma, key in (
        (CORNER_HEIGHTS_TOPIC, "corner", heights, cfg.laser_noise_m, "lasers"),
        (TIRE_COMPRESSION_TOPIC, "tire", comp, cfg.compression_noise_m, "tires"),
    ):
        streams.append(RangeStream(
            topic=topic, header_stamp_ns=stamps, log_time_ns=clock.log_time_ns,
            frame_id=tuple(f"{prefix}_{k + 1}" for k in sensor.tolist()),
            range_m=sensors.measure_ranges(true, sigma, rng[key]),
            radiation_type=1, field_of_view=0.01, min_range=0.0,
            max_range=5.0 if prefix == "corner" else 0.5,
        ))
    return tuple(streams)


def simulate(robot: Robot, plan: GaitPlan, springs: Springs,
             cfg: SimulationConfig | None = None, *,
             progress: Callable[[str], None] | None = None,
             corners_base_m: np.ndarray | None = None) -> Simulation:
    """Simulate executing ``plan`` on ``robot`` (L legs, J joints) standing on ``springs``
    (module docstring). ``corners_base_m`` (L, 3) m in {R}: where the calibration lasers
    sit (a rig's corners; default :func:`~pipeline.simulate.sensors.corner_points_base_m`)."""
    cfg = SimulationConfig() if cfg is None else cfg
    if springs.n_legs != robot.n_legs:
        raise SimulationConfigError(f"the springs are for {springs.n_legs} legs and "
                                    f"{robot.name} has {robot.n_legs}")
    if corners_base_m is not None and np.shape(corners_base_m) != (robot.n_legs, 3):
        raise SimulationConfigError(f"the rig gives {len(corners_base_m)} corners and "
                                    f"{robot.name} has {robot.n_legs} legs: one per leg")
    say = progress or (lambda _msg: None)
    rng = _rngs(cfg.seed)
    calibration = plan.kind == CALIBRATION_KIND
    schedule = schedule_plan(plan, cfg, cfg.calibration_hold_s if calibration else None)
    js_clock = timing.joint_state_clock(schedule.duration_s, cfg, rng["timing_joint"])
    say(f"joint states: {len(js_clock)} samples over {schedule.duration_s:.1f} s")
    state = physics(robot, schedule, springs, js_clock.t_s, cfg)
    switches = branch_switches(robot, schedule, js_clock.t_s, state.q_rad)
    if switches and cfg.strict_continuity:
        raise PlanExecutionError(
            f"executing the plan: {describe_switch(switches[0])} (an IK branch switch: the "
            f"interpolated path is not continuous within the joint limits; {len(switches)} "
            "such jumps in all); fix the plan's waypoints"
        )
    offsets = sensors.encoder_offsets(robot.n_joints, cfg, rng["offsets"])
    position, velocity = sensors.measure_joints(state.q_rad, js_clock.t_s, cfg, rng["encoders"],
                                                offsets)
    bias = sensors.torque_bias(robot.tau_max_nm, cfg, rng["torque"])
    effort = sensors.measure_torques(state.tau_nm, robot.tau_max_nm, bias, cfg, rng["torque"])
    joints = JointStateStream(js_clock.header_stamp_ns, js_clock.log_time_ns,
                              robot.joint_names, position, velocity, effort)
    imu_clk = timing.imu_clock(schedule.duration_s, cfg, rng["timing_imu"])
    say(f"IMU: {len(imu_clk)} samples")
    imu_state = physics(robot, schedule, springs, imu_clk.t_s, cfg)
    link_rot, link_pos = imu_placement_base(robot)
    att, gyro, acc = sensors.measure_imu(imu_state.base_pose[:, 3:], imu_state.base_pose[:, :3],
                                         imu_clk.t_s, cfg, rng["imu"], link_rot_base=link_rot,
                                         link_pos_base_m=link_pos)
    imu = ImuStream(imu_clk.header_stamp_ns, imu_clk.log_time_ns, att, gyro, acc)
    want_ranges = calibration if cfg.ranges is None else cfg.ranges
    ranges = (_range_streams(robot, schedule, springs, cfg, rng, corners_base_m)
              if want_ranges else ())
    if ranges:
        say(f"calibration ranges: {len(ranges[0])} readings per topic")
    truth = Truth(t=js_clock.header_stamp_ns * 1e-9, base_pose=state.base_pose, q=state.q_rad,
                  forces=state.compliant.forces_world_n, in_contact=state.compliant.in_contact,
                  tau=state.tau_nm, tau_ratio=state.tau_ratio)
    meta = _meta(robot, plan, springs, cfg, schedule, bias, len(js_clock), len(imu_clk),
                 [r.topic for r in ranges])
    saturated = state.limit_overrun_rad > 0
    meta["joint_limit_saturation"] = {
        "samples": int(saturated.sum()),
        "max_overrun_deg": float(np.rad2deg(state.limit_overrun_rad.max(initial=0.0))),
    }
    meta["ik_branch_switches"] = switches
    _ground_truth(meta, cfg, springs, state, js_clock.header_stamp_ns * 1e-9)
    if not is_athlete(robot):  # ATHLETE's sidecars keep their keys (the sample logs)
        meta["robot_identity"] = robot_identity(robot)
        meta["imu_link"] = {"link": robot.imu_link, "rotation_in_base": link_rot.tolist(),
                            "position_in_base_m": link_pos.tolist()}
        if ranges:
            corners = (sensors.corner_points_base_m(robot) if corners_base_m is None
                       else np.asarray(corners_base_m, dtype=float))
            meta["corners_base_m"] = corners.tolist()
    if cfg.encoder_offset_deg:
        meta["encoder_offset_rad"] = offsets.tolist()
    if switches:
        say(f"warning: {len(switches)} IK branch switches (joint jumps between two samples), "
            f"first: {describe_switch(switches[0])}; they are listed in the truth sidecar")
    if saturated.any():
        say(f"warning: the plan's path passes a joint limit at {int(saturated.sum())} samples "
            f"(by up to {meta['joint_limit_saturation']['max_overrun_deg']:.3f} deg); the "
            "joints stop at their limits")
    return Simulation(streams=SensorStreams(joints, imu, ranges), truth=truth, meta=meta,
                      physics=state, schedule=schedule, torque_bias_nm=bias,
                      joint_clock=js_clock, imu_clock=imu_clk,
                      imu_base_pose=imu_state.base_pose)


def _meta(robot: Robot, plan: GaitPlan, springs: Springs, cfg: SimulationConfig,
          schedule: Schedule, bias: np.ndarray, n_joint: int, n_imu: int,
          range_topics: list[str]) -> dict[str, Any]:
    t0 = cfg.t0_ns * 1e-9
    moves = [{"index": tm.move.index, "step": tm.move.step, "kind": tm.move.kind,
              "leg": tm.move.leg, "label": tm.move.label,
              "t_start": t0 + tm.t_start, "t_end": t0 + tm.t_end} for tm in schedule.moves]
    topics = [DEFAULT_TOPICS["joint_states"], DEFAULT_TOPICS["imu"], *range_topics]
    return {
        "swaylab_version": __version__,
        "robot": robot.name,
        "payload_kg": float(robot.payload_kg),
        "seed": cfg.seed,
        "gait": plan.kind,
        "springs": springs_to_json(springs),
        "moves": moves,
        "still_windows": [[t0 + a, t0 + b] for a, b in schedule.still_windows()],
        "t0_s": t0,
        "duration_s": schedule.duration_s,
        "n_samples": n_joint,
        "n_imu_samples": n_imu,
        "joint_names": list(robot.joint_names),
        "torque_bias_nm": bias.tolist(),
        "config": cfg.to_dict(),
        "topics": topics,
        "time_base": "t and move times: joint-state header stamps in s; IMU header = t0 + "
                     "imu_offset_s + (1 + imu_skew_ppm 1e-6) (t - t0) + jitter",
        "units": {"t": "s", "base_pose": "m, quaternion xyzw", "q": "rad", "forces": "N, {W}",
                  "tau": "N m (motor torque holding the pose, tau_grav - J^T F)",
                  "tau_ratio": "|tau| / tau_max", "springs": "N/m (f_break_n: N)"},
        "plan": plan.to_dict(),
    }


def _ground_truth(meta: dict[str, Any], cfg: SimulationConfig, springs: Springs,
                  state: PhysicsState, t_s: np.ndarray) -> None:
    """The soft patches' footfalls (each stance's effective k_zz) and the slips, in the
    sidecar's JSON (only when set: other sidecars are unchanged)."""
    if cfg.soft_patches:
        meta["footfalls"] = footfall_stiffness_truth(
            t_s, state.compliant.in_contact,
            patch_factors(cfg.soft_patches, state.contacts_commanded_m),
            state.contacts_commanded_m, springs)
    if cfg.slips:
        meta["slips"] = slip_truth(cfg.slips, cfg.t0_ns * 1e-9)
