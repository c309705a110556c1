"""The estimate's input checks: the robot's joints in a Telemetry, its length and clock, and
the springs used when none are given.

In: a :class:`~pipeline.ingest.telemetry.Telemetry` and a robot (and optional springs). Out:
the telemetry's column of each robot joint (J,), the sample times (N,) s; the springs and the
text naming their source. Raises JointMismatchError / TelemetryValueError with what to do.
"""

from __future__ import annotations

import numpy as np

from pipeline.estimate.errors import JointMismatchError, TelemetryValueError
from pipeline.ingest.telemetry import Telemetry
from pipeline.robot.model import Robot
from pipeline.statics.springs import Springs, default_k_n_per_m, kgf_per_mm_text

MIN_SAMPLES = 8
"""Fewest joint-state samples an estimate takes."""

BLAS_THREADS = 1
"""BLAS threads while estimating: its matrices are small (3 x 3 per sample, the stiffness
fit's ~2000 x 100 Jacobian), where more threads only wait for each other; on 2 shared cores a
window took 2-6 x longer with two OpenBLAS threads than with one. Parallel work is over
windows or logs (``swaylab batch``), not inside a BLAS call."""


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


def check_telemetry(telemetry: Telemetry, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """(robot joint columns (J,), sample times (N,) s); TelemetryValueError when too short or
    not strictly increasing."""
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
    return cols, t


def springs_and_source(springs: Springs | None, springs_source: str | None, robot: Robot
                        ) -> tuple[Springs, str]:
    """The springs to use and where they came from (when none are given, the robot's default:
    its file's ``[defaults] k_zz``, else 4 kgf/mm, on every axis)."""
    if springs is None:
        k = default_k_n_per_m(robot.default_k_zz_n_m)
        return Springs.uniform(robot.n_legs, k), f"default {kgf_per_mm_text(k)}"
    return springs, springs_source or "given"
