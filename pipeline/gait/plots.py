"""Figures of a prediction (matplotlib, Agg): built here, saved by :func:`save_figure`.

In: a :class:`~pipeline.gait.predict.Prediction` and, for the contour, a
:class:`~pipeline.gait.contour.ContourGrid`. Out: matplotlib Figures:

* :func:`fig_ratio_per_move` -- max torque ratio per move for every approach (thesis Figs. 4.14,
  6.18's underlying curves), 100 % line, x ticks every step with the thesis shorthand;
* :func:`fig_body_path` -- the body centre's path in the ground plane per approach (Fig. 4.12);
* :func:`fig_contour` -- contours of the max torque ratio over (x_b, y_b) for one step with the
  reference and optimal offsets marked and the infeasible region hatched (Figs. 4.1, 4.4).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from pipeline.fileio.outputs import atomic_file
from pipeline.gait.contour import ContourGrid
from pipeline.gait.predict import DEMO_PAYLOAD_KG, Prediction

COLOURS = {"reference": "k", "sway": "tab:blue", "tangential_lp": "tab:orange",
           "full_lp": "tab:green", "sway_tangential_lp": "tab:red", "sway_full_lp": "tab:purple"}


def fig_ratio_per_move(pred: Prediction) -> Figure:
    """Max torque ratio (%) per move, all approaches, aligned by step and move kind."""
    fig, ax = plt.subplots(figsize=(14, 4.5))
    order = {"shift_before": 0, "lift": 1, "swing": 2, "plant": 3, "shift": 4}
    for name, a in pred.approaches.items():
        xs, ys = [], []
        sway_like = a.plan.kind != "reference"
        for m in a.cost.moves:
            kind = m.kind
            if kind == "shift" and sway_like and m.index != len(a.cost.moves) - 1:
                kind = "shift_before"
            xs.append(m.step + order[kind] / 5.0)
            ys.append(100.0 * m.max_ratio)
        ax.plot(xs, ys, "-o", ms=2.5, lw=1.0, color=COLOURS.get(name), label=f"{name} "
                f"(peak {100 * a.peak:.1f} %)")
    ax.axhline(100.0, color="r", lw=0.8, ls="--")
    ax.set_xlabel("step (points within a step: shift-to-pose, lift, swing, plant, shift)")
    ax.set_ylabel("max torque ratio of loaded legs, %")
    ax.set_xticks(np.arange(1, pred.reference.n_steps + 1))
    seq = [m.leg for m in pred.reference.moves if m.kind == "lift"]
    ax.set_xticklabels([f"↑{leg}" for leg in seq], fontsize=7)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=3)
    pay = pred.scenario.payload
    ax.set_title(f"{pred.robot_name}: predicted torque ratio per move (payload {pay:g} kg"
                 + (", the calibrated default" if pay == DEMO_PAYLOAD_KG else "") + ")")
    fig.tight_layout()
    return fig


def fig_body_path(pred: Prediction) -> Figure:
    """Body centre path (x, y) per approach with the footfalls of the reference gait."""
    fig, ax = plt.subplots(figsize=(12, 4.5))
    feet = np.array([m.goal.contacts_world_m for m in pred.reference.moves if m.kind == "plant"])
    if len(feet):
        ax.plot(feet[..., 0].ravel(), feet[..., 1].ravel(), "x", color="0.6", ms=4,
                label="footfalls")
    for name, a in pred.approaches.items():
        pts = np.array([a.plan.moves[0].start.base_pose[:3]]
                       + [m.goal.base_pose[:3] for m in a.plan.moves if m.kind == "shift"])
        ax.plot(pts[:, 0], pts[:, 1], "-o", ms=3, lw=1, color=COLOURS.get(name), label=name)
    ax.set_aspect("equal")
    ax.set_xlabel("x, m (world)")
    ax.set_ylabel("y, m")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=4, loc="upper center")
    ax.set_title("body path: poses at the start and end of each body shift")
    fig.tight_layout()
    return fig


def fig_contour(grid: ContourGrid, step: int, leg: int, optimum_xy: tuple[float, float],
                title: str = "", slice_yaw_rad: float = 0.0) -> Figure:
    """Contours of the max torque ratio (%) over (dx, dy) in a slice at the body yaw offset
    ``slice_yaw_rad`` (the optimum's), the reference (dx, dy) = (0, 0) and the optimum. The
    reference pose has yaw offset 0: its marker says whether it lies in the slice."""
    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    xx, yy = np.meshgrid(grid.dx, grid.dy)
    raw = np.where(np.isfinite(grid.raw), 100 * grid.raw, np.nan)
    levels = np.linspace(np.nanmin(raw), min(np.nanmax(raw), 200.0), 21)
    cs = ax.contourf(xx, yy, raw, levels=levels, cmap="viridis", extend="max")
    ax.contour(xx, yy, raw, levels=[100.0], colors="r", linewidths=1.2)
    fig.colorbar(cs, ax=ax, label="max torque ratio, %")
    infeasible = (~grid.feasible).astype(float)
    if infeasible.any():
        ax.contourf(xx, yy, infeasible, levels=[0.5, 1.5], colors="none", hatches=["//"])
        ax.contour(xx, yy, infeasible, levels=[0.5], colors="w", linewidths=0.8)
    in_slice = abs(slice_yaw_rad) < 1e-9
    ax.plot(0, 0, "o", color="w" if in_slice else "none", mec="k", ms=8,
            label="reference" if in_slice else
            f"reference x, y (its yaw is {np.degrees(-slice_yaw_rad):+.1f} deg from this slice)")
    ax.plot(*optimum_xy, "*", color="r", mec="k", ms=14, label="optimum")
    ax.set_xlabel("body offset dx, m")
    ax.set_ylabel("body offset dy, m")
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or f"step {step} (leg {leg} at its lift waypoint); hatched: infeasible",
                 fontsize=10)
    fig.tight_layout()
    return fig


def save_figure(fig: Figure, stem: str | Path, formats: tuple[str, ...] = ("svg", "png")
                ) -> list[Path]:
    """Save ``fig`` as ``stem.<fmt>`` for each format (temporary name, then rename)."""
    out = []
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    for fmt in formats:
        path = stem.with_suffix(f".{fmt}")
        with atomic_file(path) as tmp:  # umask mode, removed on failure and on SIGTERM
            fig.savefig(tmp, format=fmt, dpi=130)
        out.append(path)
    plt.close(fig)
    return out
