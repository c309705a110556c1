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
from reports.errors import RenderError, ResultsFileError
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


def _put(out_dir: Path, rel: str, data: str | bytes, paths: list[Path]) -> None:
    """Write ``data`` (text as UTF-8) to ``out_dir/rel`` and list the path."""
    p = out_dir / rel
    p.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(data, str):
        p.write_text(data, encoding="utf-8")
    else:
        p.write_bytes(data)
    paths.append(p)


def _write_svgs(figs: list[Any], out_dir: Path) -> list[Path]:
    """``figures/NAME.svg`` of every figure (each rendered once and kept by the figure)."""
    paths: list[Path] = []
    for f in figs:
        _put(out_dir, f"figures/{f.name}.svg", f.svg(), paths)
    return paths


def _write_data(doc: Mapping[str, Any], out_dir: Path, springs_text: str | None,
                figs: list[Any]) -> list[Path]:
    """Every file but the SVGs, the HTML and the PDF: results.json, springs.toml, the CSV
    tables, and each figure's PNG and CSV."""
    from reports.figures import png_bytes

    paths: list[Path] = []
    _put(out_dir, "results.json", results_json_text(doc), paths)
    if springs_text is not None:
        _put(out_dir, "springs.toml", springs_text, paths)
    for name, rows in tables(doc).items():
        _put(out_dir, name, csv_text(rows), paths)
    for f in figs:
        _put(out_dir, f"figures/{f.name}.csv", csv_text(f.rows), paths)
        _put(out_dir, f"figures/{f.name}.png", png_bytes(f.figure), paths)
    return paths


def _files_process(conn: Any, doc: Mapping[str, Any], out_dir: Path,
                   springs_text: str | None, figs: list[Any]) -> None:
    """The forked process of :func:`write_report_dir`: the SVGs first (then ``("svg",
    paths)`` on ``conn``), then every other file but the HTML and PDF (``("done", paths)``);
    an error is sent as ``("error", the exception)``."""
    try:
        conn.send(("svg", [str(p) for p in _write_svgs(figs, out_dir)]))
        conn.send(("done", [str(p) for p in _write_data(doc, out_dir, springs_text, figs)]))
    except BaseException as err:  # every failure goes back to the parent
        try:
            conn.send(("error", err))
        except Exception:  # an exception that does not pickle: its text
            conn.send(("error", RenderError(f"{type(err).__name__}: {err}")))
    finally:
        conn.close()


def _receive(conn: Any, want: str, proc: Any) -> list[Path]:
    """The paths of the forked process's ``want`` message (its error raised here)."""
    try:
        kind, value = conn.recv()
    except EOFError:
        proc.join()
        raise RenderError(f"the report's figure process ended without writing its files "
                          f"(exit code {proc.exitcode})") from None
    if kind == "error":
        raise value
    if kind != want:
        raise RenderError(f"the report's figure process sent {kind!r}, not {want!r}")
    return [Path(p) for p in value]


REPORT_PROCESSES = 2
"""Processes :func:`write_report_dir` writes with (1: all in this one)."""


def write_report_dir(doc: Mapping[str, Any], out_dir: Path,
                     springs_text: str | None = None, *,
                     processes: int = REPORT_PROCESSES) -> list[Path]:
    """Fill ``out_dir`` (existing, empty) with every file of the report; return the paths.

    With two ``processes`` (default) the figures are built here and a forked process
    (inheriting them) writes their SVGs, then the PNGs, the CSV tables and results.json,
    while this one imports the PDF renderer and, once the SVGs are written, renders the HTML
    (with those SVGs) and the PDF: the same files as one process writes (``processes=1``),
    in about the time of the HTML and PDF alone.
    """
    from reports.figures import build_figures, close_all

    doc = validate(dict(doc))
    figs = build_figures(doc)
    paths: list[Path] = []
    try:
        if processes > 1:
            proc, conn = _start_files_process(doc, out_dir, springs_text, figs)
            try:
                from reports.html import render_html
                from reports.pdf import render_pdf, renderer

                renderer()  # imported while the other process writes the SVGs
                svgs = _receive(conn, "svg", proc)
                for f, p in zip(figs, svgs, strict=True):
                    f.keep_svg(p.read_text(encoding="utf-8"))
                html = render_html(doc, figs)
                _put(out_dir, "report.html", html, paths)
                _put(out_dir, "report.pdf", render_pdf(html), paths)
                paths = [*svgs, *_receive(conn, "done", proc), *paths]
            finally:
                conn.close()
                if proc.is_alive():
                    proc.terminate()
                proc.join()
        else:
            from reports.html import render_html
            from reports.pdf import render_pdf

            paths += _write_svgs(figs, out_dir) + _write_data(doc, out_dir, springs_text, figs)
            html = render_html(doc, figs)
            _put(out_dir, "report.html", html, paths)
            _put(out_dir, "report.pdf", render_pdf(html), paths)
    finally:
        close_all(figs)
    return paths


def _start_files_process(doc: Mapping[str, Any], out_dir: Path, springs_text: str | None,
                         figs: list[Any]) -> tuple[Any, Any]:
    """Fork :func:`_files_process` (it inherits the document and the built figures); return
    the process and the receiving end of its pipe."""
    import multiprocessing

    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_files_process, args=(send, doc, out_dir, springs_text, figs),
                       name="swaylab-report-files", daemon=True)
    proc.start()
    send.close()
    return proc, recv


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
