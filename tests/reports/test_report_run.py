"""``swaylab run`` end to end on a shipped walk, checked against its truth sidecar (the test
reads the truth; the stages never do), with a damaged second walk and another robot's log."""

from __future__ import annotations

import contextlib
import io
import json
import re
from pathlib import Path

import numpy as np
import pytest

from pipeline.cli.main import main
from pipeline.fileio.springs_file import read_springs_file, springs_file_text
from pipeline.logio.synthetic import synthetic_streams
from pipeline.logio.write import write_log
from pipeline.statics.springs import Springs

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_logs"
REF = SAMPLES / "walk_reference.mcap"


def _truth_springs_file(tmp: Path) -> Path:
    sp = json.loads((SAMPLES / "walk_reference.truth.json").read_text())["springs"]
    springs = Springs.create(6, np.array(sp["k_xx"]), np.array(sp["k_yy"]), np.array(sp["k_zz"]))
    path = tmp / "true_springs.toml"
    path.write_text(springs_file_text(springs))
    return path


@pytest.fixture(scope="module")
def run_out(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int, str]:
    tmp = tmp_path_factory.mktemp("run")
    broken = tmp / "walk_sway.mcap"
    broken.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 8)  # a truncated, damaged log
    out = tmp / "out"
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = main(["run", "--springs", str(_truth_springs_file(tmp)), "--reference",
                     str(REF), "--sway", str(broken), "-o", str(out)])
    return out, code, stdout.getvalue()


def test_run_reports_the_walk_as_the_truth_has_it(run_out: tuple[Path, int, str]) -> None:
    out, code, _ = run_out
    assert code == 1  # the damaged sway walk is a failed stage ...
    doc = json.loads((out / "results.json").read_text())
    assert doc["complete"] is False
    assert [f["item"] for f in doc["failures"]] == ["walk_sway.mcap"]
    assert doc["sway"]["status"] == "failed" and doc["sway"]["steps"] == []
    # ... and the reference walk is all there, against its truth
    truth = json.loads((SAMPLES / "walk_reference.truth.json").read_text())
    npz = np.load(SAMPLES / "walk_reference.truth.npz")
    steps = doc["reference"]["steps"]
    lifts = [m for m in truth["moves"] if m["kind"] == "lift"]
    assert [s["leg"] for s in steps] == [m["leg"] for m in lifts]
    tr = npz["tau_ratio"].reshape(len(npz["t"]), 6, 6)
    loaded = np.where(npz["in_contact"][:, :, None], tr, 0.0).reshape(len(npz["t"]), 36)
    t0 = doc["reference"]["t0_s"]
    assert t0 == pytest.approx(float(npz["t"][0]), abs=1e-6)
    for s in steps:
        win = (npz["t"] >= t0 + s["t_start"]) & (npz["t"] <= t0 + s["t_end"])
        true_peak = float(loaded[win].max())
        assert abs(s["estimated_peak"] - true_peak) < 0.02, s
        assert abs(s["measured_peak"] - true_peak) < 0.04, s
        assert s["predicted_reference_peak"] is not None and s["predicted_sway_peak"] is not None
    names = [a["name"] for a in doc["reference"]["approaches"]]
    assert names == ["reference", "sway", "tangential_lp", "full_lp", "sway_tangential_lp",
                     "sway_full_lp"]
    # the springs file is that of docs/formats.md and holds what every stage used
    sf = read_springs_file(out / "springs.toml", 6)
    assert np.allclose(sf.springs.k_zz_n_per_m, truth["springs"]["k_zz"])
    html = (out / "report.html").read_text()
    assert "INCOMPLETE REPORT" in html and "walk_sway.mcap" in html
    for s in steps:  # every step row of the report shows results.json's numbers
        cells = r"(?:(?!</tr>).)*?".join(re.escape(f"{100 * s[k]:.1f} %") for k in
                            ("measured_peak", "estimated_peak", "predicted_reference_peak",
                             "predicted_sway_peak"))
        row = rf"<tr><td>{s['step']}</td><td>{s['leg']}</td>(?:(?!</tr>).)*?{cells}"
        assert re.search(row, html, re.S), s
    for name in ("timeline_reference", "steps_reference", "approaches_reference"):
        for ext in ("svg", "png", "csv"):
            assert (out / "figures" / f"{name}.{ext}").stat().st_size > 0


def test_the_verdict_of_the_walk_is_its_truth_s_and_a_failed_walk_has_none(
        run_out: tuple[Path, int, str]) -> None:
    out, _, stdout = run_out
    doc = json.loads((out / "results.json").read_text())
    npz = np.load(SAMPLES / "walk_reference.truth.npz")
    tr = npz["tau_ratio"].reshape(len(npz["t"]), 6, 6)
    loaded = np.where(npz["in_contact"][:, :, None], tr, 0.0).reshape(len(npz["t"]), 36)
    i, j = np.unravel_index(int(np.argmax(loaded)), loaded.shape)
    t0 = doc["reference"]["t0_s"]
    true_step = next(s["step"] for s in doc["reference"]["steps"]
                     if t0 + s["t_start"] <= npz["t"][i] <= t0 + s["t_end"])
    v = doc["reference"]["verdict"]
    assert v["estimated"]["peak"] == pytest.approx(float(loaded[i, j]), abs=0.02)
    assert v["measured"]["peak"] == pytest.approx(float(loaded[i, j]), abs=0.04)
    assert v["estimated"]["step"] == true_step
    peak = max(v["measured"]["peak"], v["estimated"]["peak"])
    assert v["level"] == ("FAIL" if peak > 1.0 else "WARN" if peak > 0.9 else "PASS")
    assert doc["sway"]["verdict"]["level"] == "NO DATA"
    assert "ingest failed" in doc["sway"]["verdict"]["reason"]
    assert doc["verdict"]["level"] == "NO DATA"  # the walk is below 100 %: the failed one rules
    assert doc["verdict"]["walks"] == {"reference": v["level"], "sway": "NO DATA"}
    last = stdout.strip().splitlines()[-1]
    m = v["measured"]
    assert last.startswith(f"verdict: NO DATA — reference: {v['level']}, measured "
                           f"{100 * m['peak']:.1f} % at step {m['step']} ({m['joint']})")
    html = (out / "report.html").read_text()
    assert html.index("VERDICT: NO DATA") < html.index("INCOMPLETE REPORT")


def test_report_rebuild_gives_the_same_bytes(run_out: tuple[Path, int, str]) -> None:
    out, _, _ = run_out
    html, pdf = (out / "report.html").read_bytes(), (out / "report.pdf").read_bytes()
    assert main(["report", str(out)]) == 0
    assert (out / "report.html").read_bytes() == html
    assert (out / "report.pdf").read_bytes() == pdf


def _error_lines(stderr: str) -> list[str]:
    """The lines of stderr that are not ``swaylab run``'s per-stage lines."""
    return [ln for ln in stderr.strip().splitlines() if not ln.startswith("swaylab run: ")]


def test_logs_of_different_robots_are_refused(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    other = tmp_path / "quadruped.mcap"
    names = tuple(f"leg{i}_{j}" for i in range(1, 5) for j in ("hip", "thigh", "knee"))
    write_log(synthetic_streams(2.0, joint_names=names, ranges=False), other, "mcap")
    out = tmp_path / "out"
    assert main(["run", "--springs", str(_truth_springs_file(tmp_path)), "--reference", str(REF),
                 "--sway", str(other), "-o", str(out)]) == 1
    err = _error_lines(capsys.readouterr().err)
    assert len(err) == 1 and "logs of different robots" in err[0] and "quadruped.mcap" in err[0]
    assert not out.exists()  # nothing presented as a report


def test_a_calibration_that_identifies_nothing_leaves_the_walk_and_says_so(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A walk given as the calibration run holds no pose that separates the feet: the fit is
    refused, the walk is estimated on the default springs, and the report says both."""
    out = tmp_path / "out"
    code = main(["run", "--calibration", str(SAMPLES / "walk_sway.mcap"), "--reference",
                 str(REF), "--approaches", "reference,sway", "-o", str(out)])
    assert code == 1
    text = capsys.readouterr().err
    err = _error_lines(text)
    assert len(err) == 1 and "calibrate walk_sway.mcap" in err[0] and "INCOMPLETE" in err[0]
    # stderr is no terminal here: one line per stage instead of progress bars, error last
    stages = re.findall(r"^swaylab run: (\w+) (\S+): (\w+) in [\d.]+ s$", text, re.M)
    assert [(s, i) for s, i, _ in stages] == [
        ("ingest", "walk_sway.mcap"), ("ingest", "walk_reference.mcap"),
        ("calibrate", "walk_sway.mcap"), ("estimate", "walk_reference.mcap"),
        ("predict", "walk_reference.mcap")]
    assert stages[2][2] == "FAILED" and text.strip().splitlines()[-1] == err[0]
    doc = json.loads((out / "results.json").read_text())
    assert [f["stage"] for f in doc["failures"]] == ["calibrate"]
    assert "cannot separate the spring constants" in doc["failures"][0]["error"]
    assert doc["springs"]["mode"] == "default" and "calibration failed" in doc["springs"]["source"]
    assert np.allclose(doc["springs"]["k_zz"], 4.0 * 9806.65)
    assert len(doc["reference"]["steps"]) == 8
    assert [a["name"] for a in doc["reference"]["approaches"]] == ["reference", "sway"]
    html = (out / "report.html").read_text()
    assert "calibrate failed" in html and "INCOMPLETE REPORT" in html


def test_a_walk_of_another_schedule_is_predicted_over_its_own_footfalls(tmp_path: Path) -> None:
    """Three steps out of face 2 (leg order 1-6-5), standing 1.9 m high on a 1.7 m foot
    circle, 0.7 m strides, slower shifts, other springs and seed: the planner's reference gait
    over the logged footfalls costs what the log's truth says, step by step."""
    from pipeline.gait.reference import plan_reference_gait
    from pipeline.robot.model import default_robot
    from pipeline.robot.poses import driving_pose
    from pipeline.simulate.config import SimulationConfig
    from pipeline.simulate.output import write_simulation
    from pipeline.simulate.plans import first_steps
    from pipeline.simulate.run import simulate
    from pipeline.simulate.springs_truth import true_springs

    robot = default_robot()
    plan = first_steps(plan_reference_gait(robot, face=2, distance_m=2.1, step_length_m=0.7,
                                           start=driving_pose(robot, 1.9, 1.7)), 3)
    springs = true_springs(6, np.random.default_rng(7))
    sim = simulate(robot, plan, springs, SimulationConfig(seed=7, shift_s=3.0, hold_s=0.3))
    log, npz_path, _ = write_simulation(sim, tmp_path / "walk.mcap", "mcap")
    sfile = tmp_path / "springs.toml"
    sfile.write_text(springs_file_text(springs))
    out = tmp_path / "out"
    assert main(["run", "--springs", str(sfile), "--reference", str(log), "--approaches",
                 "reference,sway", "-o", str(out)]) == 0
    doc = json.loads((out / "results.json").read_text())
    walk = doc["reference"]
    assert [s["leg"] for s in walk["steps"]] == [1, 6, 5]
    npz = np.load(npz_path)
    n = len(npz["t"])
    loaded = np.where(npz["in_contact"][:, :, None], npz["tau_ratio"].reshape(n, 6, 6), 0.0)
    for s in walk["steps"]:
        win = (npz["t"] >= walk["t0_s"] + s["t_start"]) & (npz["t"] <= walk["t0_s"] + s["t_end"])
        true_peak = float(loaded[win].max())
        assert abs(s["estimated_peak"] - true_peak) < 0.02, s
        assert abs(s["predicted_reference_peak"] - true_peak) < 0.02, s
