"""HTML pages of a batch: ``index.html`` over every log and one page per log.

In: results rows (:mod:`pipeline.batch.rows`), the batch settings, and for a log page its moves,
warnings, flagged sensors, the files written and an SVG figure. Out: HTML text (no file I/O).
Rendered with Jinja2 from this package's templates with autoescaping on for every value, as in
the report: log paths, joint names, warnings and error messages come from untrusted logs and
are always shown as text. The only markup inserted unescaped is the SVG that
:func:`pipeline.batch.figure.tau_ratio_svg` drew (matplotlib escapes its text).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import cache
from pathlib import PurePosixPath
from typing import Any

import jinja2
from markupsafe import Markup

from pipeline import __version__
from pipeline.batch.rows import QUALITY_COUNTS, move_label

DASH = "—"
QUALITY_LABELS: tuple[str, ...] = (
    *QUALITY_COUNTS, "gaps", "lost_ranges", "salvaged_ranges", "imu_samples_outside",
    "warnings")


def pct(value: Any) -> str:
    """Ratio as a percentage with one decimal; missing -> an em dash."""
    if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(value):
        return DASH
    return f"{100.0 * value:.1f} %"


def num(value: Any) -> str:
    """A number with two decimals; missing -> an em dash."""
    if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(value):
        return DASH
    return f"{value:.2f}"


@cache
def environment() -> jinja2.Environment:
    """The Jinja2 environment over the package templates, autoescape on."""
    env = jinja2.Environment(loader=jinja2.PackageLoader("pipeline.batch", "templates"),
                             autoescape=True, undefined=jinja2.StrictUndefined)
    env.filters["pct"] = pct
    env.filters["num"] = num
    return env


def _minus(value: Any, t0_s: float) -> float:
    return float(value) - t0_s if isinstance(value, int | float) else math.nan


def page_href(folder: str) -> str:
    """Link from ``index.html`` to a log's page."""
    return str(PurePosixPath("logs") / folder / "index.html")


def _view(row: dict[str, Any]) -> dict[str, Any]:
    view = dict(row)
    view["log_name"] = PurePosixPath(str(row["log"]).replace("\\", "/")).name or row["log"]
    view["href"] = page_href(str(row["folder"]))
    view["quality_total"] = sum(int(row.get(k) or 0) for k in QUALITY_LABELS if k != "warnings")
    return view


def render_index(rows: Sequence[dict[str, Any]], settings: dict[str, Any]) -> str:
    """``index.html``: one table row per log, linking its page."""
    views = [_view(r) for r in rows]
    n_ok = sum(1 for r in rows if r["status"] == "ok")
    peaks = [v for v in views if v["status"] == "ok" and math.isfinite(v["peak_tau_ratio"])]
    worst = max(peaks, key=lambda v: v["peak_tau_ratio"]) if peaks else None
    return environment().get_template("index.html").render(
        rows=views, settings=settings, n_ok=n_ok, n_error=len(rows) - n_ok, worst=worst,
        version=__version__)


def render_log_page(row: dict[str, Any], settings: dict[str, Any], *,
                    moves: Sequence[dict[str, Any]] = (), warnings: Sequence[str] = (),
                    flagged: Sequence[dict[str, Any]] = (), files: Sequence[str] = (),
                    figure_svg: str = "", t0_s: float = 0.0) -> str:
    """One log's page: summary, figure, moves, flagged sensors, data quality, warnings.

    ``moves`` are ``EstimatedMove.to_dict()`` entries (a ``label`` is added here, and their
    times are shown from ``t0_s``, the first sample's stamp); ``files`` are paths relative to
    the page.
    """
    listed = [{**m, "label": move_label(str(m["kind"]), int(m["leg"]), int(m["step"])),
               "start_s": _minus(m.get("t_start"), t0_s), "end_s": _minus(m.get("t_end"), t0_s)}
              for m in moves]
    quality = [(k, row.get(k, 0)) for k in QUALITY_LABELS]
    return environment().get_template("log.html").render(
        row=_view(row), settings=settings, moves=listed, warnings=list(warnings),
        flagged=list(flagged), files=list(files), quality=quality,
        figure=Markup(figure_svg) if figure_svg else "", version=__version__)
