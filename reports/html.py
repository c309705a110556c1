"""The HTML report: one self-contained file rendered from a results document with Jinja2.

In: a validated results document (:mod:`reports.schema`) and, optionally, figures already
built from it (:func:`reports.figures.build_figures`). Out: the HTML text -- inline CSS and
SVG, no JavaScript, nothing fetched. Autoescaping is on for every value: topic names,
frame_ids, joint names, warnings and file names come from logs and are shown as text.
The template (``templates/report.html``, package data) lays out the sections after thesis
Figs. 7.3-7.6 and 6.18; the tables come from :mod:`reports.compare`; the environment, number
formatters and labels are the rendering toolkit's (:mod:`reports.render`), shared with the
batch pages.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import jinja2
from markupsafe import Markup

from reports import compare
from reports.errors import RenderError
from reports.figures import ReportFigure, build_figures, close_all
from reports.render import DASH, environment, num


def verdict(value: Any, limit: float) -> str:
    """``pass``, ``fail`` (above ``limit``) or ``n/a``."""
    if not isinstance(value, int | float) or not math.isfinite(value):
        return "n/a"
    return "fail" if value > limit else "pass"


def summarise(value: Any) -> str:
    """A short text of a number, a list (its largest entry) or a mapping (key: value)."""
    if isinstance(value, Mapping):
        return "; ".join(f"{k}: {summarise(v)}" for k, v in value.items()) or DASH
    if isinstance(value, list):
        vals = [v for v in value if isinstance(v, int | float) and math.isfinite(v)]
        return f"max {max(vals):.3g} over {len(vals)}" if vals else DASH
    if isinstance(value, int | float) and not isinstance(value, bool):
        return num(value, ".3g")
    return DASH if value is None else str(value)


def calibration_view(cal: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """The calibration section with what the template sorts and prints added."""
    if cal is None:
        return None
    res = [{**r, "abs_normalised": abs(r["normalised"]) if isinstance(r.get("normalised"),
                                                                    int | float) else 0.0}
           for r in cal.get("residuals") or []]
    loho = cal.get("loho_error")
    if isinstance(loho, Mapping) and "rms_normalised" in loho:  # calibration's own summary
        text = (f"RMS {num(loho.get('rms_normalised'), '.2f')} σ, worst "
                f"{num(loho.get('max_abs_normalised'), '.2f')} σ (hold {loho.get('worst_hold')})")
        rms = loho.get("rms")
        if isinstance(rms, Mapping):
            text += "; " + ", ".join(f"{k} {num(1e3 * v, '.2f')} mm" for k, v in rms.items()
                                     if isinstance(v, int | float))
    else:
        text = summarise(loho)
    return {**cal, "residuals": res, "loho_summary": text}


MAX_ROWS = 60
"""Tables longer than this show their MAX_ROWS most loaded rows (in order) and say where the
rest is: a one-hour walk has hundreds of steps, and every row is in the CSV tables."""
PDF_ROWS = 15
"""The PDF (the print stylesheet of the same HTML) lists a long table's PDF_ROWS most loaded
rows of those the HTML shows, and says so: WeasyPrint's cost grows with the cells it lays
out (the four 60-row tables of a one-hour walk took 2-3 s of its render)."""


def _load(row: Mapping[str, Any], keys: tuple[str, ...]) -> float:
    vals = [abs(row[k]) for k in keys if isinstance(row.get(k), int | float)]
    return max(vals) if vals else -1.0


def _top(rows: list[Any], keys: tuple[str, ...], limit: int) -> list[int]:
    """Indices of the ``limit`` rows with the largest max |row[k]| over keys, in order (ties:
    the earlier row)."""
    order = sorted(range(len(rows)), key=lambda i: _load(rows[i], keys), reverse=True)
    return sorted(order[:limit])


def shown(rows: list[Any], *keys: str, limit: int = MAX_ROWS,
          pdf_limit: int = PDF_ROWS) -> dict[str, Any]:
    """``{"rows": at most limit rows (the largest by max |row[k]| over keys, kept in order),
    "omitted": how many were left out, "total": how many there are, "pdf": per shown row
    whether the PDF lists it too (the pdf_limit largest of them), "pdf_rows": how many it
    lists}``."""
    keep = list(range(len(rows))) if len(rows) <= limit else _top(rows, keys, limit)
    out = [rows[i] for i in keep]
    in_pdf = set(_top(out, keys, pdf_limit))
    return {"rows": out, "omitted": len(rows) - len(out), "total": len(rows),
            "pdf": [i in in_pdf for i in range(len(out))], "pdf_rows": len(in_pdf)}


def context(doc: Mapping[str, Any], figures: list[ReportFigure]) -> dict[str, Any]:
    """Everything the template shows, derived from ``doc`` only."""
    cut = compare.sway_cut_rows(doc)
    agree = compare.agreement_rows(doc)
    thr = compare.threshold_rows(doc)
    highlights = compare.highlights(cut, doc)
    return {
        "doc": doc, "run": doc["run"], "springs": doc["springs"],
        "calibration": calibration_view(doc["calibration"]), "walks": compare.walks(doc),
        "move_rows": compare.move_rows(doc),
        "limit": float(doc["run"]["thresholds"]["fail_ratio"]),
        "warn": float(doc["run"]["thresholds"]["warn_ratio"]),
        "sway_cut": cut, "cut_highlights": highlights,
        "agreement": agree, "agreement_summary": compare.agreement_summary(agree),
        "threshold_summary": compare.threshold_summary(thr),
        "threshold_failures": [r for r in thr if r["status"] == "fail"],
        "figures": {f.name: {"title": f.title, "caption": f.caption,
                             "svg": Markup(f.svg())} for f in figures},
        "sources": compare.SOURCES, "judged_sources": compare.judged_sources,
        "verdict": verdict, "shown": shown,
        "leg": lambda n: compare.leg_label(doc, n),
        "thesis_robot": compare.is_thesis_robot(doc),
    }


def render_html(doc: Mapping[str, Any], figures: list[ReportFigure] | None = None) -> str:
    """The report's HTML text (module docstring). Figures are built here when not given
    (and then released)."""
    own = figures is None
    figs = build_figures(doc) if figures is None else figures
    try:
        return environment().get_template("report.html").render(**context(doc, figs))
    except jinja2.TemplateError as err:
        raise RenderError(f"report template failed: {type(err).__name__}: {err}") from err
    finally:
        if own:
            close_all(figs)
