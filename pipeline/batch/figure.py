"""The figure of a log's page: the largest torque ratio per sample, estimated and measured.

In: ``t`` (N,) s, ``max_tau_ratio`` and ``max_tau_ratio_measured`` (N,) (dimensionless,
|tau / tau_max| over loaded-leg joints; NaN where invalid), and the moves' (t_start, t_end)
in s. Out: SVG text, drawn with the report's toolkit (:mod:`reports.render.style`: the same
colours, labels and legend placement as the report's timeline; no pyplot state, so it is safe
in worker threads). Time is shown from the first sample; moves are shaded; 100 % (saturation)
is a dashed line.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from reports.render.style import COLOURS, LABELS, legend_above, new_figure, svg_text

MAX_POINTS = 4000
"""Samples drawn at most (a stride keeps the SVG small for long logs)."""


def tau_ratio_svg(t: NDArray[np.float64], max_tau_ratio: NDArray[np.float64],
                  max_tau_ratio_measured: NDArray[np.float64],
                  moves: Sequence[tuple[float, float]] = ()) -> str:
    """SVG of the two max-torque-ratio curves over time (percent), moves shaded."""
    stride = max(1, int(np.ceil(t.size / MAX_POINTS)))
    t0 = float(t[0]) if t.size else 0.0
    ts = t[::stride] - t0
    fig = new_figure(9.0, 3.2)
    ax = fig.add_subplot(1, 1, 1)
    for start, end in moves:
        ax.axvspan(start - t0, end - t0, color=COLOURS["span"], lw=0)
    ax.plot(ts, 100.0 * max_tau_ratio_measured[::stride], lw=0.6, color=COLOURS["measured"],
            label=LABELS["measured"])
    ax.plot(ts, 100.0 * max_tau_ratio[::stride], lw=1.0, color=COLOURS["estimated"],
            label=LABELS["estimated"])
    ax.axhline(100.0, color=COLOURS["limit"], ls="--", lw=0.8)
    ax.set_xlabel("time from first sample, s")
    ax.set_ylabel("max torque ratio, % τmax")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    legend_above(fig, ax, ncol=2)
    return svg_text(fig)
