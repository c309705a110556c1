"""The report as a person sees it: HTML through headless Chromium, PDF through poppler.

Every number checked is chosen in ``_docs.py``; the test formats it itself (``104.6 %``) and
looks for it where a reader would. Chromium and poppler tests skip (with the reason) when the
programs are missing; ``.ci/run`` installs them.
"""

from __future__ import annotations

import html as htmlmod
import os
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import markupsafe
import numpy as np
import pytest

from reports.html import PDF_ROWS, render_html
from reports.pdf import plain_groups, render_pdf
from reports.schema import validate
from reports.write import write_report_dir
from tests.reports._docs import EVIL, REFERENCE_STEPS, SWAY_STEPS, make_doc

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
PDFTOTEXT = shutil.which("pdftotext")
PDFTOPPM = shutil.which("pdftoppm")
SECTIONS = ("Summary", "The run", "Calibration", "Reference walk", "Sway walk",
            "What sway brings", "Approaches, payload capacity, tolerances and friction",
            "Torque sensors", "Thresholds", "Agreement")


class _Collect(HTMLParser):
    """Tags seen and visible text (script/style content excluded)."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[str] = []
        self.attrs: list[tuple[str, str | None]] = []
        self.text: list[str] = []
        self._skip = 0

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append(tag)
        self.attrs += attrs
        if tag in ("style", "script"):
            self._skip += 1

    def handle_endtag(self, tag: str) -> None:
        if tag in ("style", "script"):
            self._skip -= 1

    def handle_data(self, data: str) -> None:
        if not self._skip:
            self.text.append(data)


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("report")
    doc = make_doc()  # a log-borne name even inside a figure (the approaches' tick labels)
    doc["reference"]["approaches"].append({**doc["reference"]["approaches"][0], "name": EVIL})
    write_report_dir(doc, d, springs_text=None)
    return d


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def test_html_is_self_contained_escaped_and_shows_the_numbers(report_dir: Path) -> None:
    text = (report_dir / "report.html").read_text(encoding="utf-8")
    p = _Collect()
    p.feed(text)
    assert "script" not in p.tags  # the log's <script> never becomes an element
    assert not {"img", "link", "iframe", "object", "embed"} & set(p.tags)
    assert not [v for k, v in p.attrs if k in ("src", "href") and v]  # nothing fetched
    visible = " ".join(" ".join(p.text).split())
    assert EVIL in visible  # shown as text (warnings, a topic name, a flagged joint)
    assert str(markupsafe.escape(EVIL)) in text
    for title in SECTIONS:
        assert title in visible
    # the step-5 row of the reference walk: the four peaks, as chosen in _docs
    _leg, meas, est, pr, ps = REFERENCE_STEPS[4]
    row = re.search(r"<tr><td>5</td><td>2</td>.*?</tr>", text, re.S)
    assert row is not None
    cells = re.findall(r">([0-9.]+ %)<", row.group(0))
    assert cells == [_pct(meas), _pct(est), _pct(pr), _pct(ps)]
    # the sway cut of step 5, as the thesis quotes it, and the inline figures
    assert f"{_pct(pr)} → {_pct(ps)}" in visible
    assert text.count("<svg") >= 8
    ids = re.findall(r'\sid="([^"]+)"', text)
    assert len(ids) == len(set(ids))  # figures inlined together share no element id


def test_incomplete_run_says_what_failed() -> None:
    doc = make_doc()
    doc["complete"] = False
    doc["failures"] = [{"stage": "calibrate", "item": "calibration.mcap",
                        "error": f"no hold found {EVIL}"}]
    doc["sway"] = None
    text = render_html(validate(doc))
    assert "INCOMPLETE REPORT" in text and "COMPLETE: every stage ran" not in text
    assert f"no hold found {markupsafe.escape(EVIL)}" in text
    assert "Sway walk" not in text


def test_pdf_is_deterministic_and_reads_as_the_results(report_dir: Path) -> None:
    pdf = (report_dir / "report.pdf").read_bytes()
    html = (report_dir / "report.html").read_text(encoding="utf-8")
    assert render_pdf(html) == pdf  # same HTML, same bytes
    assert pdf.startswith(b"%PDF-")
    if PDFTOTEXT is None or PDFTOPPM is None:
        pytest.skip("pdftotext/pdftoppm not installed (Debian poppler-utils; .ci/run installs)")
    out = subprocess.run([PDFTOTEXT, "-layout", str(report_dir / "report.pdf"), "-"],
                         capture_output=True, text=True, check=True, timeout=60).stdout
    flat = " ".join(out.split())
    for title in SECTIONS:
        assert title in flat
    assert EVIL in flat
    for role, steps in (("reference", REFERENCE_STEPS), ("sway", SWAY_STEPS)):
        for k, (leg, meas, est, pr, ps) in enumerate(steps, start=1):
            cells = r"\s+".join(re.escape(_pct(v)) for v in (meas, est, pr, ps))
            assert re.search(rf"^\s*{k}\s+{leg}\s+[\d.]+–[\d.]+\s+{cells}\s", out, re.M), \
                (role, k)
        peaks = [_pct(max(s[i] for s in steps)) for i in (1, 2, 3, 4)]
        assert re.search(rf"{role}\s+" + r"\s+".join(map(re.escape, peaks)), out), role
    subprocess.run([PDFTOPPM, "-r", "40", "-png", "-f", "1", "-l", "1",
                    str(report_dir / "report.pdf"), str(report_dir / "page")], check=True,
                   timeout=60)
    page = _png_rgb(next(report_dir.glob("page*.png")))
    assert page.shape[0] > page.shape[1]  # A4 portrait
    assert _red_fraction(page) > 0  # the FAIL cells of step 5 are visible on page 1


def test_pdf_bytes_do_not_depend_on_the_clock(monkeypatch: pytest.MonkeyPatch) -> None:
    """A render a day later gives the same bytes (fontTools stamps font subsets with the time)."""
    import time

    html = "<html><body><h1>Torque sensors</h1><pre>leg2_knee_pitch 104.6 %</pre></body></html>"
    monkeypatch.delenv("SOURCE_DATE_EPOCH", raising=False)
    first = render_pdf(html)
    now = time.time()
    monkeypatch.setattr(time, "time", lambda: now + 86400.0)
    assert render_pdf(html) == first
    assert "SOURCE_DATE_EPOCH" not in os.environ  # the render leaves it unset


def _png_rgb(path: Path) -> np.ndarray:
    import matplotlib.image as mpimg

    img = mpimg.imread(path)
    return (np.asarray(img)[..., :3] * 255).astype(np.uint8)


def _red_fraction(img: np.ndarray) -> float:
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return float(np.mean((r > 180) & (g < 80) & (b < 80)))


@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (Debian chromium; "
                    ".ci/run installs it)")
def test_chromium_renders_the_report(report_dir: Path, tmp_path: Path) -> None:
    assert CHROMIUM is not None
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={tmp_path / 'profile'}", "--hide-scrollbars"]
    url = (report_dir / "report.html").as_uri()
    dom = subprocess.run([CHROMIUM, *flags, "--dump-dom", url], capture_output=True,
                         text=True, timeout=120, check=True).stdout
    assert "<script" not in dom  # no script element in the page Chromium built
    assert htmlmod.escape(EVIL, quote=False) in dom
    shot = tmp_path / "shot.png"
    subprocess.run([CHROMIUM, *flags, "--window-size=1200,1000", f"--screenshot={shot}", url],
                   capture_output=True, timeout=120, check=True)
    img = _png_rgb(shot)
    assert img.shape[:2] == (1000, 1200)
    white = np.mean(img.min(axis=2) > 245)
    assert 0.3 < white < 0.98  # a page with content, not blank, not a solid block
    assert _red_fraction(img) > 0.0005  # the red FAIL cells of the summary table


def test_a_long_walk_shows_its_most_loaded_rows_and_says_where_the_rest_is() -> None:
    text = render_html(validate(_long_doc()))  # step 138: the one a reader must not miss
    assert "140 more are in <code>steps.csv</code>" in text
    assert "123.4 %" in text
    body = text[text.index('id="walk-reference"'):text.index('id="walk-sway"')]
    per_step = body[body.index("<h3>Per step</h3>"):body.index("<h3>Per move</h3>")]
    # the HTML shows 60 rows; the PDF (print stylesheet) the 15 most loaded of them
    assert per_step.count("<tr><td>") + per_step.count('<tr class="screen-only"><td>') == 60
    assert per_step.count("<tr><td>") == PDF_ROWS
    assert (f"The PDF lists the {PDF_ROWS} rows with the highest peaks of the 60 the HTML "
            "report shows; all 200 are in <code>steps.csv</code>") in per_step


def _long_doc() -> dict[str, Any]:
    """make_doc's reference walk repeated to 200 steps, step 138 the most loaded of all."""
    doc = make_doc()
    base = doc["reference"]["steps"]
    doc["reference"]["steps"] = [
        {**s, "step": 5 * k + s["step"], "t_start": 30.0 * k + s["t_start"],
         "t_end": 30.0 * k + s["t_end"]} for k in range(40) for s in base]
    doc["reference"]["steps"][137]["estimated_peak"] = 1.234
    return doc


@pytest.mark.skipif(PDFTOTEXT is None, reason="pdftotext not installed (Debian poppler-utils; "
                    ".ci/run installs it)")
def test_the_pdf_summarises_a_long_table_with_its_worst_steps(tmp_path: Path) -> None:
    """The PDF's per-step table: the PDF_ROWS steps of highest peak (the HTML's top rows),
    the most loaded first among them; a step below them only in the HTML and the CSV."""
    assert PDFTOTEXT is not None
    doc = validate(_long_doc())
    steps = doc["reference"]["steps"]
    html = render_html(doc)
    (tmp_path / "r.pdf").write_bytes(render_pdf(html))
    out = subprocess.run([PDFTOTEXT, "-layout", str(tmp_path / "r.pdf"), "-"],
                         capture_output=True, text=True, check=True, timeout=60).stdout
    part = out[out.index("Per step"):out.index("Per move")]
    listed = [int(m) for m in re.findall(r"^\s*(\d+)\s+\d\s+[\d.]+–[\d.]+", part, re.M)]

    def load(s: dict[str, Any]) -> float:
        return max(abs(s[k]) for k in ("measured_peak", "estimated_peak",
                                       "predicted_reference_peak", "predicted_sway_peak"))
    worst = sorted(steps, key=load, reverse=True)[:PDF_ROWS]
    assert listed == sorted(s["step"] for s in worst)  # in step order
    assert 138 in listed and "123.4 %" in part
    least = min(steps, key=load)["step"]
    body = html[html.index('id="walk-reference"'):html.index('id="walk-sway"')]
    per_step = body[body.index("<h3>Per step</h3>"):body.index("<h3>Per move</h3>")]
    assert least not in listed and f"<tr><td>{least}</td>" not in per_step
    assert per_step.count('<tr class="screen-only">') == 60 - PDF_ROWS  # in the HTML only
    assert f"The PDF lists the {PDF_ROWS} rows" in " ".join(part.split())


def test_the_pdf_draws_the_figures_and_fetches_nothing(tmp_path: Path,
                                                       caplog: pytest.LogCaptureFixture) -> None:
    """An inline SVG figure is drawn in the PDF (a red square on the page); a URL other than
    the figures' own data is refused, not fetched."""
    if PDFTOPPM is None:
        pytest.skip("pdftoppm not installed (Debian poppler-utils; .ci/run installs it)")
    secret = tmp_path / "secret.png"
    secret.write_bytes(b"not an image")
    svg = ('<svg xmlns="http://www.w3.org/2000/svg" width="200pt" height="200pt" '
           'viewBox="0 0 200 200"><rect x="0" y="0" width="200" height="200" '
           'style="fill: #ff0000"/></svg>')
    html = (f"<html><body><figure>{svg}<figcaption>red</figcaption></figure>"
            f'<img src="{secret.as_uri()}"></body></html>')
    (tmp_path / "f.pdf").write_bytes(render_pdf(html))
    subprocess.run([PDFTOPPM, "-r", "40", "-png", "-f", "1", "-l", "1", str(tmp_path / "f.pdf"),
                    str(tmp_path / "page")], check=True, timeout=60)
    page = _png_rgb(next(tmp_path.glob("page*.png")))
    # 200 pt square on an A4 page (595 x 842 pt): about 8 % of it red
    assert 0.05 < _red_fraction(page) < 0.12
    refused = [r.getMessage() for r in caplog.records
               if "the report fetches nothing (asked for 'file://" in r.getMessage()]
    assert len(refused) == 1 and secret.as_uri() in refused[0]  # the one URL, not fetched


def test_summary_shades_what_a_walk_did_and_says_each_cut_once() -> None:
    """The sway walk's row leaves the reference gait's prediction (a comparison: what that
    gait would have done over the same footfalls) unshaded; the reference walk's row shades
    it. Both walks' predicted cuts read the same here, so they are one line, with one arrow."""
    doc = make_doc()
    apart = render_html(validate(doc))  # the sway walk's predicted sway differs: two lines
    assert len(re.findall(r'<p class="highlight">predicted over the (reference|sway) walk',
                          apart)) == 2
    for ref, sway in zip(doc["reference"]["steps"], doc["sway"]["steps"], strict=True):
        sway["predicted_sway_peak"] = ref["predicted_sway_peak"]  # the same footfalls
    text = render_html(validate(doc))
    summary = text[text.index('id="summary"'):text.index('id="run"')]
    rows = dict(re.findall(r"<tr><td class=\"text\">(reference|sway)</td>(.*?)</tr>", summary,
                           re.S))
    ref_pred = max(s[3] for s in REFERENCE_STEPS)  # 106.2 %: above the fail ratio
    assert f'<td class="fail">{_pct(ref_pred)}</td>' in rows["reference"]
    assert f'<td class="other">{_pct(max(s[3] for s in SWAY_STEPS))}</td>' in rows["sway"]
    assert f'<td class="other">{_pct(max(s[4] for s in REFERENCE_STEPS))}</td>' in \
        rows["reference"]
    lines = re.findall(r'<p class="highlight">(.*?)</p>', summary, re.S)
    predicted = [ln for ln in lines if ln.startswith("predicted")]
    assert len(predicted) == 1 and "reference walk" in predicted[0] and "sway walk" in \
        predicted[0]
    assert "-&gt;" not in summary and "->" not in summary
    assert len(lines) == 3  # the predicted cut, then the logged walks' estimated and measured


def test_the_pdf_leaves_out_only_the_groups_that_carry_nothing_but_an_id() -> None:
    svg = ('<svg><metadata><rdf:RDF>x</rdf:RDF></metadata><g id="figure_1"><g id="patch_1">'
           '<path d="M 0 0 L 1 1"/></g><g id="axis_3"/><g clip-path="url(#p1)">'
           '<g><use x="1"/></g></g><g id="t" transform="scale(2)"><text>a</text></g>'
           '<g style="fill: red"/></g></svg>')
    assert plain_groups(svg) == ('<svg><path d="M 0 0 L 1 1"/><g clip-path="url(#p1)">'
                                 '<use x="1"/></g><g id="t" transform="scale(2)">'
                                 '<text>a</text></g><g style="fill: red"/></svg>')
