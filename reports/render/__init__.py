"""The rendering toolkit every swaylab page and figure is made with: the report
(:mod:`reports.html`, :mod:`reports.figures`) and the batch pages (``pipeline.batch.pages``,
``pipeline.batch.figure``).

In: numbers (SI, ratios as fractions of tau_max) and plain dicts. Out: text (HTML, SVG) and
matplotlib figures; no file I/O, no stage imported.

* :mod:`reports.render.formats` -- the number formatters (percent, count, mm, s, kgf/mm);
* :mod:`reports.render.jinja` -- the one Jinja2 environment (``reports/templates``, the batch
  pages under ``templates/batch/``), autoescaped, with those formatters as filters;
* :mod:`reports.render.style` -- the torque-ratio sources' colours and labels, and the
  matplotlib figure, SVG and PNG helpers (deterministic output, no pyplot state).
"""

from reports.render.formats import DASH, count, kgf_mm, mm, num, pct, seconds
from reports.render.jinja import environment, render
from reports.render.style import (
    COLOURS,
    LABELS,
    SHORT_LABELS,
    legend_above,
    new_figure,
    png_bytes,
    svg_text,
)

__all__ = ["COLOURS", "DASH", "LABELS", "SHORT_LABELS", "count", "environment", "kgf_mm",
           "legend_above", "mm", "new_figure", "num", "pct", "png_bytes", "render", "seconds",
           "svg_text"]
