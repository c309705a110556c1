"""Springs for a batch from a calibration run: ``--calibration LOG`` (thesis 2.5, 7.5.2).

In: the calibration log's path and the robot. Out: the fitted
:class:`~pipeline.statics.springs.Springs` (:func:`calibration.calibrate` on the log's
telemetry, default rig, automatic mode and model), computed once on the client before any log
of the batch is submitted, so every log is estimated with the same springs.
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
    from calibration import calibrate

    return calibrate(ingest(log, mapping), robot).springs
