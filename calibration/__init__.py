"""Spring-constant calibration (thesis 2.5, 7.5.2): tire stiffness fitted from calibration runs.

In: a calibration log's :class:`~pipeline.ingest.telemetry.Telemetry`, the robot, optionally a
rig file. Out: a :class:`Calibration` (fitted :class:`~pipeline.statics.springs.Springs`, their
uncertainty, identifiability, residuals) and the springs file (docs/formats.md).

    from calibration import calibrate, load_rig
    cal = calibrate(telemetry, robot, rig=load_rig("rig.toml", robot), mode="auto")
"""

from calibration.api import calibrate
from calibration.errors import CalibrationError, UnidentifiedError
from calibration.output import write_calibration_report, write_springs
from calibration.result import Calibration
from calibration.rig import Rig, default_rig, load_rig

__all__ = ["Calibration", "CalibrationError", "Rig", "UnidentifiedError", "calibrate",
           "default_rig", "load_rig", "write_calibration_report", "write_springs"]
