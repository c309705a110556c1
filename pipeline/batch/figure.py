"""The figure of a log's page: the largest torque ratio per sample, estimated and measured.

In: ``t`` (N,) s, ``max_tau_ratio`` and ``max_tau_ratio_measured`` (N,) (dimensionless,
|tau / tau_max| over loaded-leg joints; NaN where invalid), and the moves' (t_start, t_end)
in s. Out: SVG text (matplotlib, Agg; no pyplot state, so it is safe in worker threads).
Time is shown from the first sample; moves are shaded; 100 % (saturation) is a dashed line.
"""

from __future__ import annotations

import io
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

MAX_POINTS = 4000
"""Samples drawn at most (a stride keeps the SVG small for long logs)."""


def tau_ratio_svg(t: NDArray[np.float64], max_tau_ratio: NDArray[np.float64],
                  max_tau_ratio_measured: NDArray[np.float64],
                  moves: Sequence[tuple[float, float]] = ()) -> str:
    """SVG of the two max-torque-ratio curves over time (percent), moves shaded."""
    from matplotlib.backends.backend_svg import FigureCanvasSVG
    from matplotlib.figure import Figure

    stride = max(1, int(np.ceil(t.size / MAX_POINTS)))
    t0 = float(t[0]) if t.size else 0.0
    ts = t[::stride] - t0
    fig = Figure(figsize=(9.0, 3.2))
    FigureCanvasSVG(fig)
    ax = fig.add_subplot(1, 1, 1)
    for start, end in moves:
        ax.axvspan(start - t0, end - t0, color="0.92", lw=0)
    ax.plot(ts, 100.0 * max_tau_ratio[::stride], lw=1.0, label="estimated (statics)")
    ax.plot(ts, 100.0 * max_tau_ratio_measured[::stride], lw=0.8, alpha=0.8,
            label="measured (bias-corrected sensors)")
    ax.axhline(100.0, color="k", ls="--", lw=0.8)
    ax.set_xlabel("time from first sample, s")
    ax.set_ylabel("max τ/τmax over loaded legs, %")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    buf = io.StringIO()
    fig.savefig(buf, format="svg")
    text = buf.getvalue()
    start = text.find("<svg")
    return text[start:] if start >= 0 else text
