"""``swaylab run --robot quadruped -o out`` end to end on the quadruped's shipped sample logs
(sample_logs/quadruped/: its calibration run and its crawl and sway walks, with truth).

The issue's acceptance for the quadruped: the run is complete (every stage ran, the report
written: HTML, PDF, results.json, the CSV tables, the figures), its results record the
quadruped, every step's predicted sway peak is at most the predicted reference peak, and,
against the truth sidecars the stages never read: the IMU-only calibration within 2 % of the
true k_zz, and the estimate the run made (the same log, robot and springs file) within 1
point of the true torque ratios outside transitions (a change of the true contact set
+- TRANSITION_S). Measured: springs within 0.73 %; the estimate within 0.15 points (reference
walk) and 0.08 points (sway walk), forces 0.05 % of W/4 RMS; per step the predicted sway peak
3.2 to 12.0 points below the reference's on the reference walk's footfalls.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pipeline.cli.main import main
from pipeline.cli.options import robot_path
from pipeline.estimate import estimate_log
from pipeline.fileio.springs_file import read_springs_file
from pipeline.ingest import ingest
from pipeline.ingest.mapping import TopicMapping, with_robot_log_names
from pipeline.job.errors import SampleLogsNotFoundError
from pipeline.job.samples import find_sample_logs
from pipeline.robot.model import Robot, load_robot_file
from pipeline.robot.quadruped import quadruped_robot_file
from pipeline.robot.shipped import shipped_robot_file, shipped_robot_name
from pipeline.simulate.truth import read_truth

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs" / "quadruped"
TRANSITION_S = 0.25
"""Half-width of the window around a change of the true contact set, s."""
LEG_NAMES = ["LF", "RF", "LH", "RH"]


@pytest.fixture(scope="module")
def quad() -> Robot:
    return load_robot_file(quadruped_robot_file())


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One run on the sample logs (found by --robot quadruped alone): reference and sway
    predicted, no payload capacity (the other approaches: the sway walk's full run, README)."""
    out = tmp_path_factory.mktemp("quad") / "out"
    assert main(["run", "--robot", "quadruped", "-o", str(out), "--approaches",
                 "reference,sway", "--capacity", "none"]) == 0
    return out


@pytest.fixture(scope="module")
def results(run_dir: Path) -> dict[str, Any]:
    doc: dict[str, Any] = json.loads((run_dir / "results.json").read_text())
    return doc


def test_the_report_is_complete_and_records_the_quadruped(run_dir: Path,
                                                          results: dict[str, Any]) -> None:
    assert results["complete"] is True and results["failures"] == []
    assert results["robot"]["n_legs"] == 4 and results["robot"]["joints_per_leg"] == 3
    assert results["robot"]["leg_names"] == LEG_NAMES
    assert results["robot"]["robot_file"] == "quadruped.toml"
    assert results["run"]["robot"]["n_joints"] == 12
    assert [log["name"] for log in results["run"]["logs"]] == [
        "calibration.mcap", "walk_reference.mcap", "walk_sway.mcap"]
    assert all(s["status"] == "ok" for s in results["run"]["stages"])
    html = (run_dir / "report.html").read_text()
    assert "COMPLETE: every stage ran" in html and "INCOMPLETE" not in html
    assert "legs LF, RF, LH, RH" in html and "Calibration: IMU-only (no rig file)" in html
    assert (run_dir / "report.pdf").read_bytes().startswith(b"%PDF")
    for name in ("steps", "moves", "footfalls", "sway_cut", "approaches", "thresholds",
                 "agreement", "sensors", "springs"):
        assert (run_dir / f"{name}.csv").is_file(), name
    for role in ("reference", "sway"):
        for fig in ("timeline", "steps", "approaches", "terrain", "torque_bias"):
            for ext in ("svg", "png", "csv"):
                assert (run_dir / "figures" / f"{fig}_{role}.{ext}").is_file()
    springs_csv = (run_dir / "springs.csv").read_text().splitlines()
    assert [row.split(",")[:2] for row in springs_csv[1:]] == [
        [str(i + 1), n] for i, n in enumerate(LEG_NAMES)]


def test_every_step_predicted_and_sway_no_worse_than_the_reference(
        results: dict[str, Any]) -> None:
    for role in ("reference", "sway"):
        truth = read_truth(SAMPLES / f"walk_{role}.mcap")[1]
        steps = results[role]["steps"]
        assert [s["step"] for s in steps] == sorted({m["step"] for m in truth["moves"]
                                                     if m["step"]})
        for s in steps:
            ref, sway = s["predicted_reference_peak"], s["predicted_sway_peak"]
            assert ref is not None and sway is not None, (role, s["step"])
            assert sway <= ref + 1e-9, (role, s["step"], sway, ref)
            assert s["leg"] == next(m["leg"] for m in truth["moves"]
                                    if m["step"] == s["step"] and m["kind"] == "lift")


def test_imu_only_calibration_recovers_the_true_springs(run_dir: Path, quad: Robot) -> None:
    fitted = read_springs_file(run_dir / "springs.toml", 4, robot=quad).springs.k_zz_n_per_m
    true = np.asarray(read_truth(SAMPLES / "calibration.mcap")[1]["springs"]["k_zz"])
    assert np.abs(fitted / true - 1).max() < 0.02


@pytest.mark.parametrize("role", ["reference", "sway"])
def test_the_runs_estimate_matches_the_truth_outside_transitions(
        role: str, run_dir: Path, quad: Robot) -> None:
    log = SAMPLES / f"walk_{role}.mcap"
    sf = read_springs_file(run_dir / "springs.toml", 4, robot=quad)
    tele = ingest(log, with_robot_log_names(TopicMapping(), quad), joint_names=quad.joint_names)
    est = estimate_log(tele, quad, springs=sf.springs,
                       imu_mounting_rotvec_rad=sf.imu_mounting_rotvec_rad)
    truth = read_truth(log)[0]
    np.testing.assert_allclose(est.t, truth.t, rtol=0, atol=1e-6)
    change = np.flatnonzero(np.diff(truth.in_contact.astype(int), axis=0).any(axis=1))
    near = np.zeros(truth.t.size, bool)
    for i in change:
        near |= np.abs(truth.t - 0.5 * (truth.t[i] + truth.t[i + 1])) <= TRANSITION_S
    rows = ~near
    assert rows.mean() > 0.8
    assert np.abs(est.tau_ratio[rows] - truth.tau_ratio[rows]).max() < 0.01
    w_per_leg = quad.weight_n / quad.n_legs
    err = est.forces[rows] - truth.forces[rows]
    assert float(np.sqrt(np.mean((err ** 2).sum(axis=-1)))) / w_per_leg < 0.005


def test_shipped_names_and_their_sample_logs(tmp_path: Path, quad: Robot,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    assert robot_path("quadruped") == shipped_robot_file("quadruped") == quadruped_robot_file()
    assert robot_path("athlete").name == "athlete.toml"
    monkeypatch.chdir(tmp_path)
    (tmp_path / "quadruped").write_text("a file of that name wins")
    assert robot_path("quadruped") == Path("quadruped")
    assert robot_path("no_such_robot") == Path("no_such_robot")
    assert shipped_robot_name(quad) == "quadruped"
    assert find_sample_logs(quad).folder == SAMPLES.resolve()
    copy = tmp_path / "copy"
    copy.mkdir()
    for suffix in (".toml", ".urdf"):
        src = quadruped_robot_file().with_suffix(suffix)
        (copy / src.name).write_bytes(src.read_bytes())
    assert shipped_robot_name(load_robot_file(copy / "quadruped.toml")) == "quadruped"
    text = (copy / "quadruped.toml").read_text().replace('name = "swaylab quadruped"',
                                                         'name = "my quadruped"')
    (copy / "quadruped.toml").write_text(text)
    mine = load_robot_file(copy / "quadruped.toml")
    assert mine.name == "my quadruped" and shipped_robot_name(mine) is None
    with pytest.raises(SampleLogsNotFoundError, match="no sample logs of my quadruped"):
        find_sample_logs(mine)


def test_the_quadruped_sample_logs_stay_small() -> None:
    total = sum(p.stat().st_size for p in SAMPLES.iterdir() if p.is_file())
    assert total < 6 * 1024 * 1024
