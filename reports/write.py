"""Write a report directory from a results document (the only module here that writes files).

In: a validated results document and a directory to fill (the temporary directory of a
:class:`~pipeline.fileio.outputs.OutputDir`, swapped in by the caller when complete). Out:

* ``results.json`` -- the document (:mod:`reports.schema`);
* ``report.html`` and ``report.pdf`` (:mod:`reports.html`, :mod:`reports.pdf`);
* the CSV tables ``steps.csv``, ``moves.csv``, ``footfalls.csv``, ``slips.csv``, ``sway_cut.csv``,
  ``approaches.csv``, ``thresholds.csv``, ``agreement.csv``, ``sensors.csv``,
  ``springs.csv`` and, with a calibration, ``calibration_residuals.csv`` (:mod:`reports.compare`;
  a ``leg`` column is followed by ``leg_name``, the robot file's name of the leg);
* ``figures/NAME.svg``, ``figures/NAME.png`` and ``figures/NAME.csv`` (its data) per figure;
* ``springs.toml`` -- the springs every stage used (docs/formats.md), when given.

:func:`rebuild_report` re-renders ``report.html`` and ``report.pdf`` of an existing output of
``swaylab run`` (its marker says so; nothing else is replaced) from its ``results.json`` alone,
each file replaced atomically. The renderers (matplotlib, WeasyPrint) are imported only when
rendering, so a bad ``results.json`` is refused in a fraction of a second.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from pipeline.fileio.markers import listed
from pipeline.fileio.outputs import atomic_file, read_marker, write_text_atomic
from reports import compare
from reports.errors import ResultsFileError
from reports.schema import load_results, results_json_text, validate


def csv_text(rows: list[dict[str, Any]]) -> str:
    """Rows as CSV text (header = the union of keys in first-seen order; None -> empty)."""
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: "" if r.get(k) is None else r.get(k) for k in keys})
    return buf.getvalue()


def _with_walk(rows_of: Callable[[dict[str, Any]], list[dict[str, Any]]],
               doc: Mapping[str, Any]) -> list[dict[str, Any]]:
    out = []
    for role, walk in compare.walks(doc):
        out += [{"walk": role, **r} for r in rows_of(walk)]
    return out


def _sensor_rows(walk: dict[str, Any]) -> list[dict[str, Any]]:
    s = walk["sensors"]
    if not s:
        return []
    return [{"joint": n, "bias_nm": b, "bias_sigma_nm": g, "flagged": n in s["flagged"]}
            for n, b, g in zip(s["joint_names"], s["bias_nm"], s["bias_sigma_nm"], strict=True)]


def _approach_rows(walk: dict[str, Any]) -> list[dict[str, Any]]:
    return [{**{k: v for k, v in a.items() if k != "tolerances"},
             **{f"min_{k}": v for k, v in (a["tolerances"] or {}).items()}}
            for a in walk["approaches"]]


def _with_leg_names(rows: list[dict[str, Any]], names: list[str]) -> list[dict[str, Any]]:
    """Rows with a ``leg`` column get ``leg_name`` after it: the robot file's name of that leg
    (empty for no leg)."""
    def name(leg: Any) -> str | None:
        if leg is None or isinstance(leg, bool | str):
            return None
        n = int(leg)
        return names[n - 1] if 1 <= n <= len(names) else None

    out = []
    for r in rows:
        if "leg" not in r:
            out.append(r)
            continue
        row: dict[str, Any] = {}
        for k, v in r.items():
            row[k] = v
            if k == "leg":
                row["leg_name"] = name(v)
        out.append(row)
    return out


def tables(doc: Mapping[str, Any]) -> dict[str, list[dict[str, Any]]]:
    """File name -> rows of every CSV table (module docstring); every table with a ``leg``
    column also names the leg (``leg_name``, the robot file's leg names) when the document
    records the robot."""
    out = {"steps.csv": compare.step_rows(doc), "moves.csv": compare.move_rows(doc),
           "sway_cut.csv": compare.sway_cut_rows(doc),
           "approaches.csv": _with_walk(_approach_rows, doc),
           "thresholds.csv": compare.threshold_rows(doc),
           "agreement.csv": compare.agreement_rows(doc),
           "sensors.csv": _with_walk(_sensor_rows, doc),
           "footfalls.csv": _with_walk(lambda w: list(w.get("footfalls") or []), doc),
           "slips.csv": _with_walk(lambda w: list(w.get("slips") or []), doc)}
    sp = doc.get("springs")
    if sp is not None:
        sig = sp["k_zz_sigma"] or [None] * len(sp["k_zz"])
        out["springs.csv"] = [{"leg": i + 1, "k_xx_n_per_m": sp["k_xx"][i],
                               "k_yy_n_per_m": sp["k_yy"][i], "k_zz_n_per_m": k,
                               "k_zz_sigma_n_per_m": sig[i], "model": sp["model"],
                               "mode": sp["mode"]} for i, k in enumerate(sp["k_zz"])]
    cal = doc.get("calibration")
    if cal is not None and cal.get("residuals"):
        out["calibration_residuals.csv"] = [dict(r) for r in cal["residuals"]]
    names = list((doc.get("robot") or {}).get("leg_names") or [])
    if names:
        out = {k: _with_leg_names(rows, names) for k, rows in out.items()}
    return out


def write_report_dir(doc: Mapping[str, Any], out_dir: Path,
                     springs_text: str | None = None) -> list[Path]:
    """Fill ``out_dir`` (existing, empty) with every file of the report; return the paths."""
    from reports.figures import build_figures, close_all, png_bytes
    from reports.html import render_html
    from reports.pdf import render_pdf

    doc = validate(dict(doc))
    paths: list[Path] = []

    def put_text(rel: str, text: str) -> None:
        p = out_dir / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text, encoding="utf-8")
        paths.append(p)

    put_text("results.json", results_json_text(doc))
    if springs_text is not None:
        put_text("springs.toml", springs_text)
    for name, rows in tables(doc).items():
        put_text(name, csv_text(rows))
    figs = build_figures(doc)
    try:
        for f in figs:
            put_text(f"figures/{f.name}.svg", f.svg())
            put_text(f"figures/{f.name}.csv", csv_text(f.rows))
            png = out_dir / "figures" / f"{f.name}.png"
            png.write_bytes(png_bytes(f.figure))
            paths.append(png)
        html = render_html(doc, figs)
    finally:
        close_all(figs)
    put_text("report.html", html)
    pdf = out_dir / "report.pdf"
    pdf.write_bytes(render_pdf(html))
    paths.append(pdf)
    return paths


RUN_COMMAND = "run"
"""The command whose output directories :func:`rebuild_report` re-renders."""


def check_report_dir(directory: str | Path) -> Path:
    """``directory`` as a Path if it is an output of ``swaylab run`` (its marker says so and
    lists ``report.html`` and ``report.pdf``), so that rebuilding replaces only swaylab's files.

    Raises:
        ResultsFileError: no such directory, or one that swaylab run did not write.
    """
    d = Path(directory)
    if not d.is_dir():
        raise ResultsFileError(f"{d}: no such directory; give the -o directory of swaylab run")
    marker = read_marker(d)
    if marker is None or marker.get("command") != RUN_COMMAND:
        raise ResultsFileError(f"{d} is not an output directory of swaylab run (no swaylab "
                               "run marker in it); swaylab report rebuilds only what swaylab "
                               "run wrote")
    own = listed(marker) or set()
    missing = [n for n in ("report.html", "report.pdf") if n not in own]
    if missing:
        raise ResultsFileError(f"{d}: its marker does not list {', '.join(missing)} as "
                               "swaylab's; rerun swaylab run instead")
    return d


def rebuild_report(directory: str | Path, doc: Mapping[str, Any] | None = None) -> list[Path]:
    """Re-render ``report.html`` and ``report.pdf`` in ``directory`` (an output of swaylab run,
    :func:`check_report_dir`) from its results.json (``doc``: already loaded from it)."""
    from reports.html import render_html
    from reports.pdf import render_pdf

    d = check_report_dir(directory)
    doc = load_results(d) if doc is None else doc
    html = render_html(doc)
    pdf = render_pdf(html)
    out = [write_text_atomic(d / "report.html", html)]
    with atomic_file(d / "report.pdf") as tmp:
        tmp.write_bytes(pdf)
    return [*out, d / "report.pdf"]
