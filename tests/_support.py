"""Helpers shared by the tests (importable as ``tests._support``)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from pipeline.logio import SensorStreams
from pipeline.robot.model import Robot


def central_difference(fun: Callable[[np.ndarray], np.ndarray], theta: np.ndarray,
                       h: float = 1e-6, axis: int = -1) -> np.ndarray:
    """The derivative of ``fun`` at ``theta`` (D,) by central differences of step ``h``, one
    column per component of ``theta`` stacked along ``axis``."""
    cols = []
    for d in range(len(theta)):
        tp, tm = theta.copy(), theta.copy()
        tp[d] += h
        tm[d] -= h
        cols.append((np.asarray(fun(tp)) - np.asarray(fun(tm))) / (2 * h))
    return np.stack(cols, axis=axis)


def random_configurations(robot: Robot, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """n random base poses (unnormalised quaternions, positions within 3 m) and joint angles
    uniform within the limits."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.q_min_rad, robot.q_max_rad, size=(n, robot.n_joints))
    pose = np.concatenate([rng.uniform(-3, 3, size=(n, 3)), rng.normal(size=(n, 4))], axis=1)
    return pose, q


def pinocchio_q(robot: Robot, pose: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Pinocchio configuration vector (nq,) of one swaylab sample: base pose (7,) with its
    quaternion normalised, joint angles (J,) placed at each joint's ``idx_q``."""
    import pinocchio as pin

    model = robot.model
    qq = pin.neutral(model)
    qq[:3] = pose[:3]
    qq[3:7] = pose[3:] / np.linalg.norm(pose[3:])
    for j, name in enumerate(robot.joint_names):
        qq[model.idx_qs[model.getJointId(name)]] = q[j]
    return qq


def with_joint_states(streams: SensorStreams, **changes: object) -> SensorStreams:
    """``streams`` with fields of its JointStateStream replaced (validated again)."""
    return replace(streams, joint_states=replace(streams.joint_states, **changes))  # type: ignore[arg-type]


def cut_streams(streams: SensorStreams, lo_ns: int, hi_ns: int) -> SensorStreams:
    """A copy of a log's joint-state and IMU streams holding only the messages stamped in
    [lo_ns, hi_ns) (a log begun or cut mid-move)."""
    from pipeline.logio.streams import ImuStream, JointStateStream

    js, imu = streams.joint_states, streams.imu
    assert imu is not None
    k = (js.header_stamp_ns >= lo_ns) & (js.header_stamp_ns < hi_ns)
    m = (imu.header_stamp_ns >= lo_ns) & (imu.header_stamp_ns < hi_ns)
    return SensorStreams(
        JointStateStream(js.header_stamp_ns[k], js.log_time_ns[k], js.names, js.position[k],
                         js.velocity[k], js.effort[k]),
        ImuStream(imu.header_stamp_ns[m], imu.log_time_ns[m], imu.orientation_xyzw[m],
                  imu.angular_velocity[m], imu.linear_acceleration[m]))


def two_walks_streams(a: SensorStreams, b: SensorStreams, pause_s: float,
                      turn_deg: float) -> SensorStreams:
    """Walk ``a``, ``pause_s`` without data, then walk ``b`` with the robot set down again
    turned by ``turn_deg`` about the vertical (its IMU attitude turned): one log, a teleport
    between its two walks."""
    from scipy.spatial.transform import Rotation

    from pipeline.logio.streams import ImuStream, JointStateStream

    ja, jb, ia, ib = a.joint_states, b.joint_states, a.imu, b.imu
    assert ia is not None and ib is not None
    shift = int(ja.header_stamp_ns[-1] + pause_s * 1e9 - jb.header_stamp_ns[0])
    turn = Rotation.from_euler("z", turn_deg, degrees=True)

    def cat(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.concatenate([x, y])

    joints = JointStateStream(cat(ja.header_stamp_ns, jb.header_stamp_ns + shift),
                              cat(ja.log_time_ns, jb.log_time_ns + shift), ja.names,
                              cat(ja.position, jb.position), cat(ja.velocity, jb.velocity),
                              cat(ja.effort, jb.effort))
    imu = ImuStream(cat(ia.header_stamp_ns, ib.header_stamp_ns + shift),
                    cat(ia.log_time_ns, ib.log_time_ns + shift),
                    cat(ia.orientation_xyzw, (turn * Rotation.from_quat(ib.orientation_xyzw))
                        .as_quat()),
                    cat(ia.angular_velocity, ib.angular_velocity),
                    cat(ia.linear_acceleration, ib.linear_acceleration))
    return SensorStreams(joints, imu)


def brakes_and_compensating_logs(robot: Robot, plan: object, springs: object,
                                 folder: Path) -> dict[bool, tuple[object, object]]:
    """The same plan simulated with the brakes (False) and sag-compensating (True) at 20 Hz,
    each written to an MCAP in ``folder`` and estimated with the true springs:
    {mode: (simulation, estimate)}."""
    from pipeline.estimate import estimate
    from pipeline.ingest import ingest
    from pipeline.logio import write_log
    from pipeline.simulate import SimulationConfig, simulate

    out: dict[bool, tuple[object, object]] = {}
    for comp in (False, True):
        cfg = SimulationConfig(seed=3, joint_rate_hz=20.0, imu_rate_hz=20.0,
                               sag_compensation=comp)
        sim = simulate(robot, plan, springs, cfg)  # type: ignore[arg-type]
        path = write_log(sim.streams, folder / f"w{int(comp)}.mcap", "mcap")
        out[comp] = (sim, estimate(ingest(path, joint_names=robot.joint_names), robot,
                                   springs=springs))  # type: ignore[arg-type]
    return out


def assert_levelled_after_each_lift(sim: object, min_dip_m: float) -> int:
    """The simulated truth of a sag-compensating walk: the chassis dips by more than
    ``min_dip_m`` while each lift's foot unloads, and is back at its height before the lift
    (1e-6 m) and level (1e-6 rad) through the swing. Returns the number of lifts."""
    from scipy.spatial.transform import Rotation

    ph = sim.physics  # type: ignore[attr-defined]  # the truth at the joint-state samples
    moves = sim.schedule.moves  # type: ignore[attr-defined]
    lifts = [k for k, tm in enumerate(moves) if tm.move.kind == "lift"]
    for k in lifts:
        during = np.flatnonzero(ph.move_index == k)
        held = ph.base_pose[during[0] - 1]  # still, all feet down, before the lift
        assert np.ptp(ph.base_pose[during, 2]) > min_dip_m
        swing = ph.move_index == k + 1
        assert swing.any()
        np.testing.assert_allclose(ph.base_pose[swing, 2], held[2], atol=1e-6)
        up = Rotation.from_quat(ph.base_pose[swing, 3:]).apply([0, 0, 1.0])
        assert np.arccos(np.clip(up[:, 2], -1, 1)).max() < 1e-6
    return len(lifts)
