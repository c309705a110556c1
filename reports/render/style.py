"""Colours, labels and the figure helpers every swaylab figure uses (matplotlib, Agg).

The four torque-ratio sources -- ``measured`` (the torque sensors, bias-corrected),
``estimated`` (the model at the logged pose), ``predicted_reference`` and ``predicted_sway``
(the planner over the walk's footfalls) -- have one colour and one label each, in the report
and on the batch pages. Figures are made without pyplot (safe in worker threads, nothing to
close); SVG output is deterministic (fixed hash salt, no date) and keeps its text as text
(escaped by matplotlib), in DejaVu Sans. An artist marked ``rasterized`` (a layer of hundreds
of markers) is one image in the SVG, at :data:`SVG_RASTER_DPI`.
"""

from __future__ import annotations

import io
import re

import matplotlib
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

COLOURS = {"measured": "tab:red", "estimated": "k", "predicted_reference": "0.55",
           "predicted_sway": "tab:blue", "limit": "r", "span": "#fde0c5"}
LABELS = {"measured": "measured (torque sensors, bias-corrected)",
          "estimated": "estimated (model at the logged pose)",
          "predicted_reference": "predicted, reference gait",
          "predicted_sway": "predicted, sway gait"}
SHORT_LABELS = {"measured": "measured peak", "estimated": "estimated peak",
                "predicted_reference": "predicted reference peak",
                "predicted_sway": "predicted sway peak"}
"""Table headers of the sources (the report's summary, the batch index)."""

matplotlib.rcParams["svg.hashsalt"] = "swaylab-report"
matplotlib.rcParams["svg.fonttype"] = "none"  # real (escaped) text: 2-3x faster PDF, searchable
matplotlib.rcParams["font.family"] = ["DejaVu Sans"]


def new_figure(width_in: float, height_in: float) -> Figure:
    """A figure with an Agg canvas and constrained layout (legends placed outside the axes
    are kept inside the figure); not registered with pyplot."""
    fig = Figure(figsize=(width_in, height_in), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def legend_above(fig: Figure, ax: object, ncol: int = 4) -> None:
    """The axes' legend in one row above the plot, where it covers no data."""
    handles, labels = ax.get_legend_handles_labels()  # type: ignore[attr-defined]
    if handles:
        fig.legend(handles, labels, loc="outside upper center", ncol=ncol, fontsize=7,
                   frameon=False)


SVG_RASTER_DPI = 200
"""Resolution of the layers a figure draws rasterized in its SVG (dense marker layers,
:data:`reports.figures.RASTER_MARKERS`); the rest of the SVG is vector."""

_ID_REF = re.compile(r'(\sid="|url\(#|xlink:href="#)([^")]+)')


def svg_text(fig: Figure, prefix: str = "") -> str:
    """The figure as an SVG element (no XML prolog, no date: deterministic). With ``prefix``
    every element id and reference to one is prefixed, so several figures inlined in one
    HTML page cannot resolve each other's clip paths or glyphs."""
    buf = io.StringIO()
    fig.savefig(buf, format="svg", dpi=SVG_RASTER_DPI, metadata={"Date": None})
    text = buf.getvalue()
    text = text[text.index("<svg"):]
    if prefix:
        text = _ID_REF.sub(lambda m: f"{m.group(1)}{prefix}-{m.group(2)}", text)
    return text


def png_bytes(fig: Figure, dpi: int = 110) -> bytes:
    """The figure as PNG bytes (no software or date stamp)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    return buf.getvalue()
