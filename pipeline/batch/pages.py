"""HTML pages of a batch: ``index.html`` over every log and one page per log.

In: results rows (:mod:`pipeline.batch.rows`), the batch settings, and for a log page its moves,
warnings, flagged sensors, the files written, an SVG figure and what kind of run the log is
(:mod:`pipeline.batch.runkind`). Out: HTML text (no file I/O).
Rendered with the report's toolkit (:mod:`reports.render`: one Jinja2 environment, the
templates ``batch/index.html`` and ``batch/log.html`` beside the report's, its stylesheet,
number formatters and source labels), with autoescaping on for every value: log paths, joint
names, warnings and error messages come from untrusted logs and are always shown as text. The
only markup inserted unescaped is the SVG that :func:`pipeline.batch.figure.tau_ratio_svg`
drew (matplotlib escapes its text). Peaks are shaded as in the report: above
``swaylab run``'s warn ratio (90 %) and fail ratio (100 % of tau_max).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import PurePosixPath
from typing import Any

from markupsafe import Markup

from pipeline import __version__
from pipeline.batch.rows import QUALITY_COUNTS, move_label
from pipeline.job.results import FAIL_RATIO, WARN_RATIO
from reports.render import render

QUALITY_LABELS: tuple[str, ...] = (
    *QUALITY_COUNTS, "gaps", "lost_ranges", "salvaged_ranges", "imu_samples_outside",
    "warnings")
KIND_TEXT = {"calibration": "calibration run, not a walk",
             "stationary": "no forward progress, not a walk"}
"""What the index says under the status of a log that is not a walk."""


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
    view["kind_text"] = KIND_TEXT.get(str(row.get("run_kind") or ""), "")
    return view


def _common() -> dict[str, Any]:
    return {"version": __version__, "limit": FAIL_RATIO, "warn": WARN_RATIO}


def render_index(rows: Sequence[dict[str, Any]], settings: dict[str, Any]) -> str:
    """``index.html``: one table row per log, linking its page."""
    views = [_view(r) for r in rows]
    ok = [v for v in views if v["status"] == "ok"]
    peaks = [v for v in ok if math.isfinite(v["peak_tau_ratio"]) and not v["kind_text"]]
    worst = max(peaks, key=lambda v: v["peak_tau_ratio"]) if peaks else None
    return render("batch/index.html", rows=views, settings=settings, n_ok=len(ok),
                  n_error=len(rows) - len(ok), worst=worst,
                  not_judged=any(not v.get("sensors_judged", True) for v in ok), **_common())


def render_log_page(row: dict[str, Any], settings: dict[str, Any], *,
                    moves: Sequence[dict[str, Any]] = (), warnings: Sequence[str] = (),
                    flagged: Sequence[dict[str, Any]] = (), files: Sequence[str] = (),
                    figure_svg: str = "", t0_s: float = 0.0, kind_note: str = "",
                    sensors_judged: bool = True) -> str:
    """One log's page: what kind of run it is, summary, figure, moves, torque sensors, data
    quality, warnings.

    ``moves`` are ``EstimatedMove.to_dict()`` entries (a ``label`` is added here, and their
    times are shown from ``t0_s``, the first sample's stamp); ``files`` are paths relative to
    the page; ``kind_note`` says why the log is not a walk ("" for a walk);
    ``sensors_judged`` is False on the default springs.
    """
    listed = [{**m, "label": move_label(str(m["kind"]), int(m["leg"]), int(m["step"])),
               "start_s": _minus(m.get("t_start"), t0_s), "end_s": _minus(m.get("t_end"), t0_s)}
              for m in moves]
    quality = [(k, row.get(k, 0)) for k in QUALITY_LABELS]
    return render("batch/log.html",
                  row=_view(row), settings=settings, moves=listed, warnings=list(warnings),
                  flagged=list(flagged), files=list(files), quality=quality,
                  figure=Markup(figure_svg) if figure_svg else "", kind_note=kind_note,
                  sensors_judged=sensors_judged, **_common())
