"""Estimation (issue 10, thesis ch. 7): a field log's Telemetry -> what every joint carried.

In: :class:`~pipeline.ingest.telemetry.Telemetry`, a robot, springs and payload. Out:
:class:`Estimate` (body pose, loaded feet, spring-mass and zero-interaction contact forces,
joint torques and torque ratios per sample; the moves and steps found in the data; the
torque sensors' biases, flags and bias-corrected readings), written by :func:`write_estimate`
to ``estimate.npz``, ``estimate.parquet``, ``moves.csv`` and ``estimate.json`` and read back
by :func:`read_estimate`.

Every command estimates a log through :func:`estimate_log` (``windowed``: window by window
in bounded memory, from a log path or a Telemetry); :func:`estimate` is one window's work.

Modules: ``api`` (:func:`estimate`), ``container``, ``smoothing``, ``motion``, ``support``,
``odometry``, ``kinematic_pose``, ``statics_pass``, ``pose_pass`` (steps 1-6 of one walk),
``attitude``, ``imu_mounting``, ``imu_check`` (the IMU in {R} and its cross-check),
``torque_sensors``, ``moves``, ``still``, ``files``, ``sources`` (rows of a log in memory or
streamed to Parquet), ``windowed`` (:func:`estimate_log`), ``prepare`` (steps 1-4, what
chains a window to the next), ``checks`` (the input checks), ``forked`` (windows in forked
worker processes), ``errors``.
"""

from pipeline.estimate.api import estimate
from pipeline.estimate.container import Estimate, EstimatedMove, EstimatedStep
from pipeline.estimate.errors import EstimateError
from pipeline.estimate.files import read_estimate, write_estimate
from pipeline.estimate.windowed import WINDOW_S, estimate_log, open_log

__all__ = ["WINDOW_S", "Estimate", "EstimateError", "EstimatedMove", "EstimatedStep",
           "estimate", "estimate_log", "open_log", "read_estimate", "write_estimate"]
