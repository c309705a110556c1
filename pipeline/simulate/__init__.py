"""The field-log simulator: a quasi-static walking test or calibration run of ATHLETE or any
legged robot on true tire (foot) springs, turned into sensor logs with a ground-truth sidecar.

In: a robot, a gait plan (:mod:`pipeline.gait`) or the calibration routine (ATHLETE's, or any
robot's from its stand), true springs and a :class:`SimulationConfig`. Out:
:class:`Simulation` (sensor streams + :class:`Truth` + metadata), written by
:func:`write_simulation` as MCAP / ROS 1 / ROS 2 plus ``NAME.truth.npz`` / ``.json``.

Modules: ``config`` (settings), ``springs_truth`` (true springs), ``calibration_routine``
(ATHLETE's), ``stand_routine`` (any robot's routine), ``plans`` (which plan), ``trajectory``
(plan -> timed commanded state), ``timing`` (clocks), ``sensors`` (noise models), ``run``
(orchestration), ``truth`` (sidecar), ``output`` (files).

The names below are imported on first use (PEP 562), so ``pipeline.simulate.config`` can be
read by the command line without loading Pinocchio.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pipeline.lazy import lazy_getattr

if TYPE_CHECKING:
    from pipeline.simulate.calibration_routine import calibration_plan
    from pipeline.simulate.config import SimulationConfig
    from pipeline.simulate.errors import SimulateError
    from pipeline.simulate.output import write_simulation
    from pipeline.simulate.plans import build_plan, first_steps
    from pipeline.simulate.run import Simulation, simulate
    from pipeline.simulate.springs_truth import true_springs
    from pipeline.simulate.stand_routine import stand_calibration_plan
    from pipeline.simulate.truth import Truth, read_truth, sidecar_paths, write_truth

_EXPORTS = {
    "calibration_plan": "calibration_routine",
    "SimulationConfig": "config",
    "SimulateError": "errors",
    "write_simulation": "output",
    "build_plan": "plans",
    "first_steps": "plans",
    "Simulation": "run",
    "simulate": "run",
    "true_springs": "springs_truth",
    "stand_calibration_plan": "stand_routine",
    "Truth": "truth",
    "read_truth": "truth",
    "sidecar_paths": "truth",
    "write_truth": "truth",
}

__all__ = [
    "SimulateError",
    "Simulation",
    "SimulationConfig",
    "Truth",
    "build_plan",
    "calibration_plan",
    "first_steps",
    "read_truth",
    "sidecar_paths",
    "simulate",
    "stand_calibration_plan",
    "true_springs",
    "write_simulation",
    "write_truth",
]


__getattr__ = lazy_getattr(__name__, _EXPORTS)
