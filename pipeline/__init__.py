"""swaylab: telemetry analysis and calibration for statically-stable walking robots.

The pipeline flows one way: log -> ``Telemetry`` (ingest) -> ``Estimate`` (estimate) ->
(+ springs from ``calibration``) -> predictions (gait) -> report (``reports``).
The foundation is :mod:`pipeline.robot` (model, batched kinematics, leg IK) and
:mod:`pipeline.statics` (thesis ch. 2: contact forces, spring-mass sag, joint torques).

``__version__`` is looked up in the installed metadata on first access (importing
``importlib.metadata`` costs ~40 ms, a fifth of the command line's start-up).
"""

from __future__ import annotations

__all__ = ["__version__"]


def __getattr__(name: str) -> str:
    """``__version__``: the installed distribution's version, computed once."""
    if name != "__version__":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        value = version("swaylab")
    except PackageNotFoundError:  # running from a source tree that is not installed
        value = "0.0.0+unknown"
    globals()["__version__"] = value
    return value
