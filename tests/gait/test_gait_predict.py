"""The six approaches on a short walk, the JSON/CSV output, payload capacity and the CLI."""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from pipeline.cli.main import main
from pipeline.gait.output import write_prediction
from pipeline.gait.payload import payload_capacity
from pipeline.gait.predict import APPROACHES, Prediction, Scenario, predict
from pipeline.robot.model import Robot

SHORT = Scenario(distance_m=1.2, workers=2)


@pytest.fixture(scope="module")
def pred(athlete: Robot) -> Prediction:
    return predict(athlete, SHORT)


def test_all_approaches_and_their_guarantees(pred: Prediction) -> None:
    assert tuple(pred.approaches) == APPROACHES
    ref = pred.approaches["reference"]
    n = pred.reference.n_steps
    assert len(ref.cost.moves) == 4 * n
    pairs = {"sway": "reference", "sway_tangential_lp": "tangential_lp",
             "sway_full_lp": "full_lp"}
    for sway_name, base_name in pairs.items():
        sway, base = pred.approaches[sway_name], pred.approaches[base_name]
        assert len(sway.cost.moves) == 4 * n + 1
        lifts_s = [m for m in sway.cost.moves if m.kind == "lift"]
        lifts_b = [m for m in base.cost.moves if m.kind == "lift"]
        for ms, mb, o in zip(lifts_s, lifts_b, sway.optima, strict=True):
            assert ms.max_ratio <= mb.max_ratio + 1e-9  # optimised pose no worse
            assert ms.max_ratio == pytest.approx(o.cost_opt, abs=1e-6)  # LP tolerance
    for name in ("tangential_lp", "full_lp", "sway_full_lp"):
        a = pred.approaches[name]
        assert a.mu_needed <= SHORT.mu_s + 1e-9
        assert all(m.max_ratio <= r.max_ratio + 1e-9 for m, r in
                   zip(a.cost.moves, ref.cost.moves, strict=False)
                   if name != "sway_full_lp")
    assert all(np.isfinite(a.peak) for a in pred.approaches.values())


def test_output_files(pred: Prediction, tmp_path: Path) -> None:
    paths = write_prediction(pred, tmp_path)
    assert {p.name for p in paths} == {"prediction.json", *(f"{a}.csv" for a in APPROACHES)}
    doc = json.loads((tmp_path / "prediction.json").read_text())
    for name in APPROACHES:
        a = doc["approaches"][name]
        ratios = [m["max_ratio"] for m in a["moves"]]
        assert a["peak_ratio"] == pytest.approx(max(ratios))
        m = a["moves"][0]
        for key in ("index", "kind", "leg", "max_ratio", "critical_joint", "body_pose",
                    "forces_n", "tolerances", "infeasible", "ssm_m", "nesm_m"):
            assert key in m
        assert len(m["forces_n"]) == 6
        with (tmp_path / f"{name}.csv").open() as fh:
            assert len(list(csv.DictReader(fh))) == len(a["moves"])
    assert doc["scenario"]["distance_m"] == 1.2
    assert not list(tmp_path.glob(".*tmp"))  # no temporary files left


def test_payload_capacity_is_where_the_peak_reaches_one(athlete: Robot) -> None:
    sc = dataclasses.replace(SHORT, approaches=("reference",), with_tolerances=False)
    cap = payload_capacity(athlete, sc, "reference")
    assert cap.converged
    assert cap.peak_at_capacity == pytest.approx(1.0, abs=1e-3)
    over = predict(athlete, dataclasses.replace(sc, payload_kg=cap.payload_kg + 5.0))
    assert over.approaches["reference"].peak > 1.0


def test_cli_writes_outputs_and_plots(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "p"
    code = main(["predict", "-o", str(out), "--distance", "0.8", "--approaches",
                 "reference,sway", "--workers", "1", "--no-tolerances"])
    assert code == 0
    names = {p.name for p in out.iterdir()}
    assert {"prediction.json", "reference.csv", "sway.csv", "ratio_per_move.svg",
            "ratio_per_move.png", "body_path.svg", "body_path.png"} <= names
    assert any(n.startswith("contour_step") and n.endswith(".png") for n in names)
    assert "reference" in capsys.readouterr().out


@pytest.mark.parametrize(("args", "match"), [
    (["--distance", "0"], "distance must be > 0"),
    (["--dofs", ""], "DOF subset is empty"),
    (["--approaches", "reference,magic"], "unknown or no approaches"),
    (["--mu-s", "-1"], "mu_s must be >= 0"),
    (["--step-length", "3"], "unreachable"),
])
def test_cli_bad_input_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture,
                                   args: list[str], match: str) -> None:
    code = main(["predict", "-o", str(tmp_path / "x"), "--workers", "1", *args])
    err = capsys.readouterr().err
    assert code == 1
    assert match in err
    assert "Traceback" not in err
