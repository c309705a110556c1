"""The verdict up front (issue 16 item 3): PASS / WARN / FAIL / NO DATA per walk and overall,
on hand-built walks whose peaks are chosen here (:mod:`tests.reports._docs`), in results.json's
schema, in thresholds.csv's warn level and as the report's first block."""

from __future__ import annotations

from typing import Any

import pytest

from pipeline.job.results import FAIL_RATIO, WARN_RATIO, failed_walk
from pipeline.job.verdict import run_verdict, verdict_line, walk_verdict
from reports.compare import threshold_rows, threshold_summary
from reports.errors import ResultsFileError
from reports.html import render_html
from reports.schema import validate
from tests.reports._docs import _walk, make_doc


def _walk_with(measured: list[float | None], estimated: list[float | None]) -> dict[str, Any]:
    """A walk of steps on legs 6, 5, 4, ... with these measured and estimated peaks (the
    swing move of each step carries the step's peak, its other moves less:
    :func:`_docs._walk`); None: no such torque ratio in that step (e.g. no torque sensors)."""
    steps = [(6 - k, m or 0.0, e or 0.0, 0.8, 0.6)
             for k, (m, e) in enumerate(zip(measured, estimated, strict=True))]
    walk = _walk("w.mcap", steps, [], "")
    for k, (m, e) in enumerate(zip(measured, estimated, strict=True), start=1):
        for key, value in (("measured_peak", m), ("estimated_peak", e)):
            if value is None:
                for row in [*walk["steps"], *walk["moves"]]:
                    if row["step"] == k:
                        row[key] = None
    return walk


def _v(measured: list[float | None], estimated: list[float | None]) -> dict[str, Any]:
    return walk_verdict(_walk_with(measured, estimated), warn_ratio=WARN_RATIO,
                        fail_ratio=FAIL_RATIO)


def test_the_levels_follow_the_highest_measured_or_estimated_peak() -> None:
    v = _v([0.85, 0.80, 0.70], [0.88, 0.81, 0.72])
    assert v["level"] == "PASS"
    assert v["estimated"] == {"peak": 0.88, "step": 1, "joint": "leg1_knee_pitch",
                              "kind": "swing", "move": 1}
    v = _v([0.70, 0.62, 0.947, 0.80, 0.55], [0.72, 0.66, 0.930, 0.81, 0.58])
    assert v["level"] == "WARN" and "measured peak 94.7 %" in v["reason"]
    assert (v["measured"]["peak"], v["measured"]["step"], v["measured"]["joint"]) == (
        0.947, 3, "leg5_knee_pitch")
    v = _v([0.96, 0.50], [0.97, 1.02])  # the model saturates where the sensors do not
    assert v["level"] == "FAIL" and v["reason"].startswith("estimated peak 102.0 %")
    assert v["estimated"]["step"] == 2


def test_the_thresholds_are_exceeded_not_reached() -> None:
    assert _v([0.90], [0.90])["level"] == "PASS"
    assert _v([1.00], [0.99])["level"] == "WARN"
    assert _v([0.5], [1.0001])["level"] == "FAIL"


def test_a_walk_without_numbers_never_passes() -> None:
    v = walk_verdict(failed_walk("w.mcap", "ingest failed: damaged"), warn_ratio=WARN_RATIO,
                     fail_ratio=FAIL_RATIO)
    assert v["level"] == "NO DATA" and "ingest failed: damaged" in v["reason"]
    assert _v([None, None], [None, None])["level"] == "NO DATA"
    only_model = _v([None, None], [0.93, 0.5])  # no torque sensors: the model alone
    assert only_model["level"] == "WARN" and "no measured torque ratios" in only_model["reason"]
    assert only_model["measured"] is None


@pytest.mark.parametrize(("levels", "overall"), [
    (("PASS", "PASS"), "PASS"), (("PASS", "WARN"), "WARN"), (("WARN", "NO DATA"), "NO DATA"),
    (("NO DATA", "FAIL"), "FAIL"), (("FAIL", "PASS"), "FAIL"), (("PASS", None), "PASS")])
def test_the_run_is_its_worst_walk(levels: tuple[str, str | None], overall: str) -> None:
    walks = {r: None if lv is None else {"level": lv, "reason": f"{lv} reason"}
             for r, lv in zip(("reference", "sway"), levels, strict=True)}
    v = run_verdict(walks)
    assert v["level"] == overall
    assert v["walks"] == {r: lv for r, lv in zip(("reference", "sway"), levels, strict=True)
                          if lv is not None}
    assert run_verdict({"reference": None, "sway": None})["level"] == "NO DATA"


def test_the_last_line_of_run_names_each_walk_s_peaks() -> None:
    doc: dict[str, Any] = {"reference": _walk_with([0.70, 0.947], [0.72, 0.931]),
                           "sway": failed_walk("s.mcap", "estimate failed: no steps")}
    for role in ("reference", "sway"):
        doc[role]["verdict"] = walk_verdict(doc[role], warn_ratio=WARN_RATIO,
                                            fail_ratio=FAIL_RATIO)
    doc["verdict"] = run_verdict({r: doc[r]["verdict"] for r in ("reference", "sway")})
    assert verdict_line(doc, ("reference", "sway")) == (
        "verdict: NO DATA — reference: WARN, measured 94.7 % at step 2 (leg6_knee_pitch), "
        "estimated 93.1 % at step 2 (leg6_knee_pitch); sway: NO DATA (no estimate: "
        "estimate failed: no steps)")


def test_thresholds_csv_carries_the_warn_level() -> None:
    doc = make_doc()
    doc["reference"] = _walk_with([0.947, 0.85], [0.93, 1.02])
    rows = [r for r in threshold_rows(doc) if r["walk"] == "reference"
            and r["kind"] == "swing"]
    status = {(r["source"], r["step"]): r["status"] for r in rows}
    assert status[("measured", 1)] == "warn" and status[("measured", 2)] == "pass"
    assert status[("estimated", 1)] == "warn" and status[("estimated", 2)] == "fail"
    summary = {(s["walk"], s["source"]): s for s in threshold_summary(threshold_rows(doc))}
    measured = summary[("reference", "measured")]
    assert (measured["status"], measured["warned"], measured["failed"]) == ("warn", 1, 0)
    assert summary[("reference", "estimated")]["status"] == "fail"


def test_the_schema_requires_the_verdicts() -> None:
    doc = make_doc()
    del doc["verdict"]
    with pytest.raises(ResultsFileError, match=r"^verdict is missing"):
        validate(doc)
    doc = make_doc()
    doc["sway"]["verdict"]["level"] = "OK"
    with pytest.raises(ResultsFileError,
                       match=r"sway\.verdict\.level must be one of PASS, WARN, NO DATA, FAIL"):
        validate(doc)
    doc = make_doc()
    doc["reference"]["verdict"]["measured"]["peak"] = -1.0
    with pytest.raises(ResultsFileError, match=r"verdict\.measured\.peak"):
        validate(doc)


def test_the_report_opens_with_the_verdict_of_each_walk() -> None:
    html = render_html(make_doc(), figures=[])
    banner = html.index("VERDICT: FAIL")
    assert banner < html.index("COMPLETE: every stage ran") < html.index('id="summary"')
    block = html[banner:html.index("</table>", banner)]
    for text in ("reference (walk_reference.mcap)", "104.6 % at step 5 (leg3_knee_pitch)",
                 "103.1 % at step 5 (leg3_knee_pitch)", "sway (walk_sway.mcap)",
                 "80.1 % at step 5 (leg3_knee_pitch)", "79.5 % at step 5 (leg3_knee_pitch)"):
        assert text in block, text
    assert block.count("<b>FAIL</b>") == 1 and block.count("<b>PASS</b>") == 1
