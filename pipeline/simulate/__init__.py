"""The field-log simulator (issue 4): a quasi-static ATHLETE walking test or calibration run
on true tire springs, turned into sensor logs with a ground-truth sidecar.

In: a robot, a gait plan (:mod:`pipeline.gait`) or the calibration routine, true springs and a
:class:`SimulationConfig`. Out: :class:`Simulation` (sensor streams + :class:`Truth` + metadata),
written by :func:`write_simulation` as MCAP / ROS 1 / ROS 2 plus ``NAME.truth.npz`` / ``.json``.

Modules: ``config`` (settings), ``springs_truth`` (true springs), ``calibration_routine``,
``plans`` (which plan), ``trajectory`` (plan -> timed commanded state), ``timing`` (clocks),
``sensors`` (noise models), ``run`` (orchestration), ``truth`` (sidecar), ``output`` (files).
"""

from pipeline.simulate.calibration_routine import calibration_plan
from pipeline.simulate.config import SimulationConfig
from pipeline.simulate.errors import SimulateError
from pipeline.simulate.output import write_simulation
from pipeline.simulate.plans import build_plan, first_steps
from pipeline.simulate.run import Simulation, simulate
from pipeline.simulate.springs_truth import load_springs_file, springs_to_dict, true_springs
from pipeline.simulate.truth import Truth, read_truth, sidecar_paths, write_truth

__all__ = [
    "SimulateError",
    "Simulation",
    "SimulationConfig",
    "Truth",
    "build_plan",
    "calibration_plan",
    "first_steps",
    "load_springs_file",
    "read_truth",
    "sidecar_paths",
    "simulate",
    "springs_to_dict",
    "true_springs",
    "write_simulation",
    "write_truth",
]
