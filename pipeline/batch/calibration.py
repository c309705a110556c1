"""Springs for a batch from a calibration run: ``--calibration LOG`` (thesis 2.5, 7.5.2).

In: the calibration log's path and the robot. Out: the fitted
:class:`~pipeline.statics.springs.Springs` (:func:`calibration.calibrate` on the log's
telemetry, the robot file's ``[defaults] rig`` or none, automatic mode and model; the log's
joint names read through the robot file's ``[log_names]``), computed once on the client
before any log of the batch is submitted, so every log is estimated with the same springs.
"""

from __future__ import annotations

from pathlib import Path

from pipeline.ingest import TopicMapping, ingest
from pipeline.robot.model import Robot
from pipeline.statics.springs import Springs


def springs_from_calibration(log: Path, robot: Robot, mapping: TopicMapping | None = None
                             ) -> Springs:
    """Fit the springs to the calibration log at ``log`` (read with ``mapping``).

    Raises:
        IngestError / CalibrationError subclasses: the log cannot be read or fitted.
    """
    from calibration import calibrate, load_rig
    from pipeline.ingest.mapping import with_robot_log_names

    rig = None if robot.default_rig_path is None else load_rig(robot.default_rig_path, robot)
    tel = ingest(log, with_robot_log_names(mapping, robot), joint_names=robot.joint_names)
    return calibrate(tel, robot, rig=rig).springs
