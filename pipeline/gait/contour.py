"""Contours of a step's cost over the body offset (x_b, y_b) (thesis Figs. 4.1, 4.4).

In: a :class:`~pipeline.gait.stepproblem.StepProblem` (stepping leg at its lift waypoint), the
grid half-widths (m) and resolution, and the values of the other offset components (e.g. the
optimal yaw). Out: :class:`ContourGrid` -- the max torque ratio of the loaded legs at every
(dx, dy) (zero-interaction forces), NaN where the pose violates a joint limit, the knee reach
or the SSM margin (what the optimiser may not use).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.gait.stepproblem import StepProblem
from pipeline.gait.sway import FEAS_TOL, feasibility


@dataclass(frozen=True)
class ContourGrid:
    """dx (nx,), dy (ny,) m; ratio (ny, nx) (NaN: infeasible); feasible (ny, nx) bool;
    raw (ny, nx) the ratio ignoring feasibility (NaN where the IK fails)."""

    dx: np.ndarray
    dy: np.ndarray
    ratio: np.ndarray
    feasible: np.ndarray
    raw: np.ndarray


def contour_grid(prob: StepProblem, half_width_m: float = 0.4, n: int = 33,
                 others: np.ndarray | None = None) -> ContourGrid:
    """Evaluate the step cost on an n x n grid of (dx, dy) offsets about the reference."""
    if "x" not in prob.dofs or "y" not in prob.dofs:
        raise ValueError("the contour needs x and y in the problem's DOF subset")
    ix, iy = prob.dofs.index("x"), prob.dofs.index("y")
    base = np.zeros(prob.n_dof) if others is None else np.array(others, float)
    dx = np.linspace(-half_width_m, half_width_m, n)
    dy = np.linspace(-half_width_m, half_width_m, n)
    raw = np.full((n, n), np.nan)
    feas = np.zeros((n, n), bool)
    for j, y in enumerate(dy):
        for i, x in enumerate(dx):
            th = base.copy()
            th[ix], th[iy] = x, y
            try:
                e = prob.evaluate(th)
            except (np.linalg.LinAlgError, ValueError):
                continue
            raw[j, i] = float(np.abs(e.ratio).max())
            feas[j, i] = feasibility(e) >= -FEAS_TOL
    return ContourGrid(dx=dx, dy=dy, ratio=np.where(feas, raw, np.nan), feasible=feas, raw=raw)
