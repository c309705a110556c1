"""swaylab: telemetry analysis and calibration for statically-stable walking robots.

The pipeline flows one way: log -> ``Telemetry`` (ingest) -> ``Estimate`` (estimate) ->
(+ springs from ``calibration``) -> predictions (gait) -> report (``reports``).
The foundation is :mod:`pipeline.robot` (model, batched kinematics, leg IK) and
:mod:`pipeline.statics` (thesis ch. 2: contact forces, spring-mass sag, joint torques).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("swaylab")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
