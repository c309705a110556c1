"""A standing robot's field log with its truth, for the ``--robot`` tests (any robot file).

The robot stands still at its robot file's ``[stand]`` angles (ATHLETE: its driving pose),
body level, its lowest foot on the ground, on uniform springs. Truth from the spring-mass
statics (thesis eqs. 2.1-2.14, :func:`pipeline.statics.pose.pose_statics`): forces (L, 3) N
in {W}, joint torques tau = tau_grav - J^T F (J,) N m. The log (MCAP, real file format):
``/joint_states`` at 50 Hz with the stand angles plus small encoder noise and the true
torques plus noise (0.1 % of tau_max) as effort, ``/imu/data`` at 100 Hz, level and still.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.logio import ImuStream, JointStateStream, SensorStreams, write_log
from pipeline.robot.model import Robot
from pipeline.robot.poses import driving_pose
from pipeline.statics.pose import pose_statics
from pipeline.statics.springs import Springs, default_k_n_per_m

T0_NS = 1_700_000_000_000_000_000
G_M_S2 = 9.80665


@dataclass(frozen=True)
class StandingTruth:
    """forces_world_n (L, 3) N {W}; tau_nm (J,) N m; weight_n; k_zz_n_per_m of the springs."""

    forces_world_n: np.ndarray
    tau_nm: np.ndarray
    weight_n: float
    k_zz_n_per_m: float


def write_standing_log(robot: Robot, path: Path, *, seconds: float = 3.0,
                       names: tuple[str, ...] | None = None, n_logged: int | None = None,
                       seed: int = 0) -> StandingTruth:
    """Write the standing log of ``robot`` at ``path`` (MCAP); ``names``: the joint names in
    the log (default the robot's); ``n_logged``: only the first that many joints are in the
    log (default all); returns the truth."""
    base, q = driving_pose(robot)  # another robot: its [stand], lowest foot on z = 0
    k_zz = default_k_n_per_m(robot.default_k_zz_n_m)
    springs = Springs.uniform(robot.n_legs, k_zz)
    st = pose_statics(robot, base, q, springs=springs)
    rng = np.random.default_rng(seed)
    n = round(seconds * 50)
    stamp = T0_NS + np.arange(n, dtype=np.int64) * 20_000_000
    pos = q[None] + rng.normal(0.0, 1e-5, (n, robot.n_joints))
    tau = st.tau_nm[0] + rng.normal(0.0, 1e-3, (n, robot.n_joints)) * robot.tau_max_nm
    k = robot.n_joints if n_logged is None else n_logged
    js = JointStateStream(stamp, stamp + 1_000_000, (names or robot.joint_names)[:k],
                          pos[:, :k], np.zeros_like(pos[:, :k]), tau[:, :k])
    m = round(seconds * 100)
    istamp = T0_NS + np.arange(m, dtype=np.int64) * 10_000_000
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (m, 1))
    imu = ImuStream(istamp, istamp + 1_000_000, quat, np.zeros((m, 3)),
                    np.tile([0.0, 0.0, G_M_S2], (m, 1)))
    write_log(SensorStreams(js, imu, ()), path, "mcap")
    return StandingTruth(st.forces_world_n[0], st.tau_nm[0], robot.weight_n, k_zz)
