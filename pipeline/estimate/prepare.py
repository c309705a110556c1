"""The first half of an estimate: a Telemetry -> every sample's pre-sag pose (steps 1-4).

In: what :func:`pipeline.estimate.estimate` takes (a Telemetry, the robot, springs, payload,
the start x, y and heading, the IMU's mounting, the ground option). Out: :class:`Prepared`:
the checked inputs and, per continuous walk of the log (:mod:`pipeline.estimate.segments`),
the :class:`~pipeline.estimate.pose_pass.PosePrefix` (geometry, IMU in {R}, ground, support
plane and the pre-sag pose (N, 7) x y z qx qy qz qw of {R} in {W}).
:func:`pipeline.estimate.api.estimate_prepared` does the rest (statics, IMU check, sensors,
moves, ground stiffness, slips) on it; ``estimate`` is the two in turn.

Why two halves: a windowed estimate (:mod:`pipeline.estimate.windowed`) starts each window
at the pre-sag pose its predecessor found for the window's first sample
(:meth:`Prepared.presag_pose`): only this half is chained from window to window, the other
(most of the work) runs for several windows at once, on the very same inputs, so the results
are those of the windows estimated one after the other.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from pipeline.estimate.checks import BLAS_THREADS, check_telemetry, springs_and_source
from pipeline.estimate.errors import EstimateOptionError
from pipeline.estimate.pose_pass import PosePrefix, pose_prefix
from pipeline.estimate.segments import Boundary, find_boundaries, telemetry_rows
from pipeline.estimate.terrain import GROUND_OPTIONS
from pipeline.estimate.torque_sensors import default_springs_warning
from pipeline.ingest.telemetry import Telemetry
from pipeline.robot.model import Robot
from pipeline.statics.springs import Springs, kgf_per_mm_text


@dataclass(frozen=True)
class Options:
    """How the second half estimates: the springs as given (None: the robot's default),
    their source, payload (kg; at ``payload_xyz_m`` (3,) in {R} or the chassis CoM), whether
    the torque sensors are judged (None: when springs are given), the IMU's mounting (3,) rad,
    whether the ground stiffness is learned and the ground model."""

    springs: Springs | None = None
    springs_source: str | None = None
    payload_kg: float = 0.0
    payload_xyz_m: np.ndarray | None = None
    judge_sensors: bool | None = None
    imu_mounting_rotvec_rad: np.ndarray | None = None
    learn_ground: bool = True
    ground: str = "auto"


@dataclass(frozen=True)
class Prepared:
    """Steps 1-4 of one log (module docstring). One continuous walk: ``prefix`` set, with the
    robot (payload added), the telemetry's column of each robot joint ``cols`` (J,), times
    ``t`` (N,) s, the springs used and their source, ``judge`` and the warnings so far.
    Several walks: ``bounds`` (where each later walk begins) and one Prepared per walk in
    ``parts`` (``prefix`` None)."""

    telemetry: Telemetry
    robot: Robot
    options: Options
    t: np.ndarray
    cols: np.ndarray
    springs: Springs | None = None
    source: str = ""
    judge: bool = False
    warnings: tuple[str, ...] = ()
    prefix: PosePrefix | None = None
    bounds: tuple[Boundary, ...] = ()
    parts: tuple[Prepared, ...] = ()

    def edges(self) -> list[int]:
        """Row edges of the walks: 0, each boundary's index, N."""
        return [0, *(b.index for b in self.bounds), len(self.t)]

    def presag_pose(self, row: int) -> np.ndarray:
        """(7,) pre-sag pose x y z qx qy qz qw of {R} in {W} at sample ``row``, as
        ``Estimate.base_pose_presag[row]`` of the finished estimate."""
        if self.prefix is not None:
            return np.asarray(self.prefix.pose.pose_presag[row])
        for part, (a, b) in zip(self.parts, itertools.pairwise(self.edges()), strict=True):
            if a <= row < b:
                return part.presag_pose(row - a)
        raise IndexError(f"row {row} outside the {len(self.t)} samples")


@threadpool_limits.wrap(limits=BLAS_THREADS, user_api="blas")
def prepare_estimate(telemetry: Telemetry, robot: Robot, options: Options, *,
                     start_xy_yaw: tuple[float, float, float] | None = None,
                     split: bool = True) -> Prepared:
    """Check the inputs and do steps 1-4 (module docstring), walk by walk when the log holds
    several (``split``; each walk then starts from its own {W}, ``start_xy_yaw`` unused).
    Raises JointMismatchError, TelemetryValueError, EstimateOptionError as
    :func:`pipeline.estimate.estimate`."""
    if options.ground not in GROUND_OPTIONS:
        raise EstimateOptionError(f"ground {options.ground!r}: choose one of "
                                  f"{', '.join(GROUND_OPTIONS)}")
    cols, t = check_telemetry(telemetry, robot)
    bounds = find_boundaries(t, np.asarray(telemetry.q, dtype=float)[:, cols],
                             telemetry.imu_quat_xyzw) if split else []
    if bounds:
        edges = [0, *(b.index for b in bounds), len(t)]
        parts = tuple(prepare_estimate(telemetry_rows(telemetry, a, b), robot, options,
                                       split=False) for a, b in itertools.pairwise(edges))
        return Prepared(telemetry, robot, options, t, cols, bounds=tuple(bounds), parts=parts)
    if options.payload_kg or options.payload_xyz_m is not None:
        robot = robot.with_payload(options.payload_kg or robot.payload_kg,
                                   None if options.payload_xyz_m is None
                                   else np.asarray(options.payload_xyz_m))
    judge = (options.springs is not None) if options.judge_sensors is None \
        else options.judge_sensors
    springs, source = springs_and_source(options.springs, options.springs_source, robot)
    warnings = list(telemetry.metadata.warnings)
    if not judge:
        warnings.append(default_springs_warning(
            kgf_per_mm_text(float(np.max(springs.k_zz_n_per_m)))))
    prefix = pose_prefix(telemetry, robot, cols, t, springs, options.imu_mounting_rotvec_rad,
                         start_xy_yaw)
    return Prepared(telemetry, robot, options, t, cols, springs, source, judge,
                    tuple(warnings), prefix)
