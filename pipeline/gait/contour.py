"""Contours of a step's cost over the body offset (x_b, y_b) (thesis Figs. 4.1, 4.4).

In: a :class:`~pipeline.gait.stepproblem.StepProblem` (stepping leg at its lift waypoint), the
grid half-widths (m) and resolution, and the values of the other offset components (e.g. the
optimal yaw); or a whole prediction (:func:`contour_figure_inputs`: the sway gait's critical
step, the slice through its optimum). Out: :class:`ContourGrid` -- the max torque ratio of
the loaded legs at every (dx, dy) (zero-interaction forces), NaN where the pose violates a
joint limit, the knee reach or the SSM margin (what the optimiser may not use).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pipeline.gait.predict import Prediction
from pipeline.gait.stepproblem import StepProblem
from pipeline.gait.sway import FEAS_TOL, feasibility, step_problems
from pipeline.robot.model import Robot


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


@dataclass(frozen=True)
class ContourFigure:
    """What :func:`pipeline.gait.plots.fig_contour` draws: the grid, the step and its leg,
    the optimum's (dx, dy) m, the slice's yaw offset (rad) and the title."""

    grid: ContourGrid
    step: int
    leg: int
    optimum_xy: tuple[float, float]
    slice_yaw_rad: float
    title: str


def contour_figure_inputs(robot: Robot, pred: Prediction, step: int | None = None,
                          half_width_m: float = 0.4, n: int = 25) -> ContourFigure:
    """The contour of ``step`` (default: the sway gait's costliest optimised step, else the
    reference peak's step) of a prediction. ``robot`` without payload (the scenario's is added).

    The grid is the (dx, dy) slice through the sway optimum: its other offset components
    (yaw, ...) held at the optimum's values, which the title states. The reference pose has
    zero offset in every component, so it lies in the slice only when the optimum's are zero.
    """
    sc = pred.scenario
    sway = pred.approaches.get("sway")
    optima = {o.step: o for o in sway.optima if o.waypoint == "lift"} if sway else {}
    if step is None:
        ref = pred.approaches.get("reference")
        pm = ref.cost.peak_move if ref is not None else None
        step = (max(optima.values(), key=lambda o: o.cost_opt).step if optima
                else pm.step if pm is not None else 1)
    heavy = robot.with_payload(sc.payload)
    prob = step_problems(heavy, pred.reference, step, sc.dofs, "lift", sc.ssm_m)[0]
    opt = optima.get(step)
    theta = np.zeros(prob.n_dof) if opt is None else opt.offset[list(prob.dof_idx)]
    ix, iy = prob.dofs.index("x"), prob.dofs.index("y")
    others = theta.copy()
    others[ix] = others[iy] = 0.0
    yaw = float(opt.offset[5]) if opt is not None else 0.0
    grid = contour_grid(prob, half_width_m, n, others)
    rest = [f"d{d} {math.degrees(v):+.1f} deg" if d in ("roll", "pitch", "yaw")
            else f"d{d} {1e3 * v:+.0f} mm"
            for d, v in zip(prob.dofs, others, strict=True) if d not in ("x", "y")]
    title = (f"step {step}, leg {prob.leg} lifted (hatched: infeasible)\nslice at the "
             f"optimum's {', '.join(rest) if rest else 'offsets'} (ZI forces)")
    return ContourFigure(grid=grid, step=step, leg=prob.leg,
                         optimum_xy=(float(theta[ix]), float(theta[iy])), slice_yaw_rad=yaw,
                         title=title)
