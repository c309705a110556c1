"""``swaylab run`` on walks that are not whole: a reference log holding two walks with the
robot carried and turned between them, and a sway log holding a stance only. The run is
complete (exit 0), each walk is predicted on its own, and results.json and the report say
plainly what the logs hold; the footfalls' ground heights and the terrain figure are there."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pipeline.cli.main import main
from pipeline.fileio.springs_file import springs_file_text
from pipeline.gait import plan_reference_gait
from pipeline.logio import write_log
from pipeline.robot.model import default_robot
from pipeline.simulate import SimulationConfig, first_steps, simulate, true_springs
from tests._support import cut_streams, two_walks_streams


@pytest.fixture(scope="module")
def run_out(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int]:
    tmp = tmp_path_factory.mktemp("segments_run")
    robot = default_robot()
    springs = true_springs(6, np.random.default_rng(9))
    plan = first_steps(plan_reference_gait(robot), 2)
    a = simulate(robot, plan, springs, SimulationConfig(seed=11))
    b = simulate(robot, plan, springs, SimulationConfig(seed=12))
    two = write_log(two_walks_streams(a.streams, b.streams, 5.0, 90.0), tmp / "two.mcap",
                    "mcap")
    first = a.meta["moves"][0]["t_start"]
    stand = write_log(cut_streams(a.streams, 0, int((first - 0.3) * 1e9)), tmp / "stand.mcap",
                      "mcap")
    sp = tmp / "springs.toml"
    sp.write_text(springs_file_text(springs))
    out = tmp / "out"
    code = main(["run", "--springs", str(sp), "--reference", str(two), "--sway", str(stand),
                 "--approaches", "reference,sway", "--capacity", "none", "-o", str(out)])
    return out, code


def test_two_walks_predicted_apart_and_said(run_out: tuple[Path, int]) -> None:
    out, code = run_out
    assert code == 0
    doc = json.loads((out / "results.json").read_text())
    assert doc["complete"] is True and doc["failures"] == []
    ref = doc["reference"]
    assert ref["summary"].startswith("the log holds 2 walks, 2 and 2 steps; the robot was "
                                     "moved while at rest at t = ")
    assert [(g["first_step"], g["n_steps"], g["prediction"]["status"])
            for g in ref["segments"]] == [(1, 2, "ok"), (3, 2, "ok")]
    assert [s["step"] for s in ref["steps"]] == [1, 2, 3, 4]
    for s in ref["steps"]:  # every step of both walks predicted, sway never worse
        assert s["predicted_reference_peak"] is not None
        assert s["predicted_sway_peak"] <= s["predicted_reference_peak"] + 1e-6
    # the two walks are the same plan: the same predicted peaks, walk by walk
    peaks = [s["predicted_reference_peak"] for s in ref["steps"]]
    assert peaks[:2] == pytest.approx(peaks[2:], abs=0.005)
    # footfalls: each walk's first stance (6 + 6) and its two plants each, on flat ground
    feet = ref["footfalls"]
    assert len(feet) == 6 + 2 + 6 + 2
    assert max(abs(f["ground_z_m"]) for f in feet) < 0.002
    html = (out / "report.html").read_text()
    assert "the log holds 2 walks, 2 and 2 steps" in html
    assert (out / "figures" / "terrain_reference.svg").is_file()
    assert (out / "footfalls.csv").read_text().startswith("walk,leg,leg_name,step,t_down,t_up")


def test_a_stance_only_walk_is_said_not_failed(run_out: tuple[Path, int]) -> None:
    out, _ = run_out
    doc = json.loads((out / "results.json").read_text())
    sway = doc["sway"]
    assert sway["status"] == "ok" and sway["steps"] == [] and sway["moves"] == []
    assert sway["summary"] == "no step: the log holds a stance only"
    assert sway["prediction"]["status"] == "skipped"
    assert "no step: the log holds a stance only" in (out / "report.html").read_text()


def test_a_step_cut_before_its_plant_is_left_to_the_estimate(tmp_path: Path) -> None:
    """A log that ends mid-swing: the planner is given the whole steps only, and why."""
    from pipeline.estimate import estimate
    from pipeline.ingest import ingest
    from pipeline.job.segments import walk_parts

    robot = default_robot()
    springs = true_springs(6, np.random.default_rng(9))
    sim = simulate(robot, first_steps(plan_reference_gait(robot), 2), springs,
                   SimulationConfig(seed=11))
    swing2 = next(m for m in sim.meta["moves"] if m["kind"] == "swing" and m["step"] == 2)
    log = write_log(cut_streams(sim.streams, 0, int(swing2["t_end"] * 1e9)),
                    tmp_path / "cut.mcap", "mcap")
    est = estimate(ingest(log), robot, springs=springs)
    assert [s.step for s in est.steps] == [1, 2]
    ((offset, part, note),) = walk_parts(est)
    assert offset == 0 and [s.step for s in part.steps] == [1]
    assert note == "step 2 is not whole (the log ends before its plant): not predicted"
