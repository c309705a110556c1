"""results.json: schema errors name the field, comparisons follow from chosen numbers, the
report command rebuilds from results.json alone, the sample logs are found."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline.cli.main import main
from pipeline.fileio.outputs import OutputDir
from pipeline.job.errors import SampleLogsNotFoundError
from pipeline.job.results import interval_peaks, peak_series, step_peaks_from_moves
from pipeline.job.samples import ENV, FILES, find_sample_logs
from reports import compare
from reports.errors import ResultsFileError
from reports.schema import load_results, results_json_text, validate
from reports.write import write_report_dir
from tests.reports._docs import REFERENCE_STEPS, SWAY_STEPS, make_doc

ROOT = Path(__file__).resolve().parents[2]


def test_schema_errors_name_the_field(tmp_path: Path) -> None:
    doc = make_doc()
    del doc["sway"]["steps"][2]["predicted_sway_peak"]
    with pytest.raises(ResultsFileError, match=r"sway\.steps\[2\]\.predicted_sway_peak is missing"):
        validate(doc)
    doc = make_doc()
    doc["reference"]["steps"][0]["measured_peak"] = -0.2
    with pytest.raises(ResultsFileError, match=r"reference\.steps\[0\]\.measured_peak"):
        validate(doc)
    bad = tmp_path / "results.json"
    bad.write_text("{not json")
    with pytest.raises(ResultsFileError, match="not JSON"):
        load_results(tmp_path)
    # a round trip through the file keeps every value
    bad.write_text(results_json_text(make_doc()))
    assert load_results(bad) == json.loads(json.dumps(make_doc()))


def test_sway_cut_and_thresholds_follow_the_chosen_numbers() -> None:
    doc = validate(make_doc())
    cut = compare.sway_cut_rows(doc)
    pred = [r for r in cut if r["comparison"] == "predicted over the reference walk's footfalls"]
    assert [r["step"] for r in pred] == [1, 2, 3, 4, 5]
    for r, (_leg, _m, _e, pr, ps) in zip(pred, REFERENCE_STEPS, strict=True):
        assert r["cut_pp"] == pytest.approx(100 * (pr - ps))
    top = compare.largest_cut(cut, "measured: reference walk → sway walk")
    assert top is not None and top["step"] == 5
    assert (top["before"], top["after"]) == (REFERENCE_STEPS[4][1], SWAY_STEPS[4][1])
    # moves are peak x (0.9, 1.0, 0.95, 0.7) in _docs: only swing (and, predicted, plant)
    # of step 5 exceed 100 %
    rows = compare.threshold_rows(doc)
    fails = {(r["walk"], r["source"], r["step"], r["kind"]) for r in rows
             if r["status"] == "fail"}
    assert fails == {("reference", "measured", 5, "swing"), ("reference", "estimated", 5, "swing"),
                     ("reference", "predicted_reference", 5, "swing"),
                     ("reference", "predicted_reference", 5, "plant"),
                     ("sway", "predicted_reference", 5, "swing"),
                     ("sway", "predicted_reference", 5, "plant")}
    summary = {(s["walk"], s["source"]): s for s in compare.threshold_summary(rows)}
    assert summary["sway", "measured"]["status"] == "pass"
    assert summary["reference", "predicted_reference"]["failed"] == 2
    agree = compare.agreement_summary(compare.agreement_rows(doc))
    ref = next(a for a in agree if a["walk"] == "reference"
               and a["difference"] == "measured - estimated")
    d = [100 * (m - e) for _l, m, e, _p, _s in REFERENCE_STEPS]
    assert ref["rms_pp"] == pytest.approx(math.sqrt(sum(x * x for x in d) / len(d)))


def test_peak_series_keeps_every_peak() -> None:
    rng = np.random.default_rng(3)
    t = np.arange(100_003) * 0.01
    y = rng.uniform(0.2, 0.6, t.size)
    spikes = rng.choice(t.size, 25, replace=False)
    y[spikes] = 0.95
    y[17] = np.nan
    s = peak_series(t, [y], max_points=1500)
    assert len(s["t"]) <= 1500
    peaks = np.array(s["values"][0], float)
    assert np.nanmax(peaks) == 0.95
    bins = np.searchsorted(np.array(s["t"]), t[spikes], side="right") - 1
    assert np.all(peaks[bins] == 0.95)  # every spike's bin shows it


def test_report_command_rebuilds_from_results_json(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    with OutputDir(out, command="run") as od:  # as swaylab run writes it, with its marker
        write_report_dir(make_doc(), od.path)
    doc = json.loads((out / "results.json").read_text())
    doc["reference"]["steps"][0]["measured_peak"] = 0.4321
    (out / "results.json").write_text(json.dumps(doc))
    assert main(["report", str(out)]) == 0
    assert "43.2 %" in (out / "report.html").read_text()
    (out / "results.json").write_text(json.dumps({**doc, "schema_version": 99}))
    before = (out / "report.html").read_bytes()
    assert main(["report", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "schema_version" in err[0]
    assert (out / "report.html").read_bytes() == before  # nothing half-replaced


def test_run_refuses_an_existing_output_before_any_work(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("the user's")
    assert main(["run", "-o", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "did not make" in err[0]
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    assert main(["run", "--springs", "x.toml", "--calibration", "y.mcap", "-o", str(out)]) == 2


def test_sample_logs_found_in_the_source_tree_and_by_env(tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    logs = find_sample_logs()
    assert logs.reference.is_file() and logs.reference.name == "walk_reference.mcap"
    monkeypatch.setenv(ENV, str(tmp_path))
    with pytest.raises(SampleLogsNotFoundError, match=ENV):
        find_sample_logs()


def test_sample_logs_found_from_a_non_editable_install(tmp_path: Path) -> None:
    """``pip install .`` copies no sample_logs into site-packages: the installed package finds
    them in the source tree pip recorded (direct_url.json), wherever that tree is."""
    src = tmp_path / "checkout"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    for pkg in ("pipeline", "calibration", "reports"):
        shutil.copytree(ROOT / pkg, src / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    (src / "sample_logs").mkdir()
    for name in FILES.values():
        shutil.copy(ROOT / "sample_logs" / name, src / "sample_logs" / name)
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                    "--target", str(target), str(src)], check=True, capture_output=True,
                   timeout=300)
    assert not (target / "sample_logs").exists()
    assert (target / "reports" / "templates" / "report.html").is_file()  # package data
    code = ("import sys; sys.path[:0] = [sys.argv[1]]; "
            "from pipeline.job.samples import find_sample_logs; print(find_sample_logs().folder)")
    env = {k: v for k, v in os.environ.items() if k != ENV}
    out = subprocess.run([sys.executable, "-S", "-c", code, str(target)], cwd=tmp_path,
                         env=env, capture_output=True, text=True, check=True, timeout=60)
    assert Path(out.stdout.strip()) == (src / "sample_logs").resolve()


def test_predicted_step_peaks_count_moves_as_the_estimate_does() -> None:
    """A step is the shift before its lift, then lift, swing, plant, each move's peak over
    the whole move (its start is the previous move's end: the planner costs only the end);
    the walk's final shift belongs to no step, an infeasible move to no peak."""
    def mv(i: int, kind: str, step: int, peak: float, bad: bool = False) -> dict[str, object]:
        return {"index": i, "kind": kind, "step": step, "leg": None if kind == "shift" else 1,
                "max_tau_ratio": peak, "critical_joint": f"j{i}", "infeasible": bad}

    moves = [mv(0, "lift", 1, 0.50), mv(1, "swing", 1, 0.61), mv(2, "plant", 1, 0.80),
             mv(3, "shift", 1, 0.30), mv(4, "lift", 2, 0.40), mv(5, "swing", 2, 0.45),
             mv(6, "plant", 2, 0.99, bad=True), mv(7, "shift", 2, 0.93)]
    got = step_peaks_from_moves(moves)
    # step 2 starts where step 1's plant ended (0.80): the estimate sees that pose in step 2
    assert got == {1: {"peak": 0.80, "critical_joint": "j2"},
                   2: {"peak": 0.80, "critical_joint": "j2"}}
    peaks = interval_peaks(moves)
    assert peaks[0] == (0.50, "j0") and peaks[4] == (0.40, "j4")
    assert peaks[6] == (0.45, "j5") and peaks[7] == (0.93, "j7")
