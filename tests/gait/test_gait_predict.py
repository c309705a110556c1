"""The six approaches on a short walk, the JSON/CSV output, payload capacity and the CLI."""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.cli.main import main
from pipeline.fileio.springs_file import read_springs_file, springs_file_text
from pipeline.gait.output import write_prediction
from pipeline.gait.payload import payload_capacity
from pipeline.gait.predict import (
    APPROACHES,
    DEMO_PAYLOAD_KG,
    ApproachResult,
    Prediction,
    Scenario,
    approach_warnings,
    predict,
)
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.statics.pose import pose_statics
from pipeline.statics.pseudoinverse import grasp_matrix
from pipeline.statics.springs import KGF_N, Springs

SHORT = Scenario(distance_m=1.2, workers=2)


@pytest.fixture(scope="module")
def pred(athlete: Robot) -> Prediction:
    return predict(athlete, SHORT)


def _check_forces(robot: Robot, a: ApproachResult, mu_s: float | None) -> None:
    """Every feasible move's forces balance the weight on the geometry they were costed at
    (kinematics recomputed at the move's pose), no foot pulls, lifted feet carry nothing and,
    for the LP approaches, every loaded foot is inside the friction pyramid (eqs. 6.8-6.14)."""
    for mv, c in zip(a.plan.moves, a.cost.moves, strict=True):
        assert not c.infeasible, (a.name, c.index, c.reason)
        f = c.forces_world_n
        kin = leg_kinematics(robot, c.base_pose, mv.goal.q_rad[None])
        g = grasp_matrix(kin.contact_world_m, kin.com_world_m)[0]
        res = g @ f.ravel() - np.array([0.0, 0.0, robot.weight_n, 0.0, 0.0, 0.0])
        tilt = (Rotation.from_quat(c.base_pose[3:])
                * Rotation.from_quat(mv.goal.base_pose[3:]).inv()).magnitude()
        assert np.abs(res[:3]).max() < 1e-6 * robot.weight_n
        assert np.abs(res[3:]).max() < robot.weight_n * (
            1.01 * robot.wheel_radius_m * tilt + 1e-6)
        assert np.all(f[~c.loaded] == 0.0) and np.all(f[c.loaded, 2] >= -1e-9)
        if mu_s is not None:
            cap = mu_s / np.sqrt(2.0) * f[c.loaded, 2] + 1e-6
            assert np.all(np.abs(f[c.loaded, :2]) <= cap[:, None]), (a.name, c.index)
            # over the feet that press (evaluate.py: f_z > 1e-6 N); a foot the LP leaves at
            # 0 N within HiGHS' tolerance (e.g. 4e-10 N) has no friction ratio to speak of
            pressed = f[c.loaded, 2] > 1e-6
            mu = np.hypot(f[c.loaded, 0], f[c.loaded, 1])[pressed] / f[c.loaded, 2][pressed]
            assert c.mu_needed == pytest.approx(float(mu.max()), abs=1e-9)


def test_all_approaches_and_their_guarantees(athlete: Robot, pred: Prediction) -> None:
    assert tuple(pred.approaches) == APPROACHES
    heavy = athlete.with_payload(pred.scenario.payload)
    ref = pred.approaches["reference"]
    n = pred.reference.n_steps
    assert len(ref.cost.moves) == 4 * n
    for name, a in pred.approaches.items():
        assert len(a.cost.moves) == (4 * n + 1 if name.startswith("sway") else 4 * n)
        _check_forces(heavy, a, SHORT.mu_s if name.endswith("lp") else None)
    # the LPs search a set that holds the zero-interaction forces (tangential forces ~0), so
    # at the same poses they cannot cost more
    for name in ("tangential_lp", "full_lp"):
        for m, r in zip(pred.approaches[name].cost.moves, ref.cost.moves, strict=True):
            assert m.max_ratio <= r.max_ratio + 1e-7
    # the full LP has more freedom than the tangential one
    for m, t in zip(pred.approaches["full_lp"].cost.moves,
                    pred.approaches["tangential_lp"].cost.moves, strict=True):
        assert m.max_ratio <= t.max_ratio + 1e-7
    # the sway costs of the lift moves are the plain statics of the optimal poses
    sway = pred.approaches["sway"]
    for o in sway.optima:
        lift = next(m for m in sway.plan.moves if m.step == o.step and m.kind == "lift")
        st = pose_statics(heavy, lift.goal.base_pose, lift.goal.q_rad,
                          loaded=lift.goal.lift_m <= 0)
        assert float(st.max_ratio[0]) == pytest.approx(o.cost_opt, abs=1e-9)
    assert sum(o.cost_opt < o.cost_ref - 0.01 for o in sway.optima) >= n // 2
    assert not pred.warnings
    assert all(np.isfinite(a.peak) for a in pred.approaches.values())


def test_infeasible_moves_are_warned_never_a_quiet_nan(pred: Prediction) -> None:
    ref = pred.approaches["reference"]
    moves = list(ref.cost.moves)
    some = [dataclasses.replace(m, infeasible=True, max_ratio=float("nan"), reason="HiGHS: x")
            if i in (3, 7) else m for i, m in enumerate(moves)]
    every = [dataclasses.replace(m, infeasible=True, max_ratio=float("nan"), reason="HiGHS: x")
             for m in moves]
    part = dataclasses.replace(ref, cost=dataclasses.replace(ref.cost, moves=tuple(some)))
    none = dataclasses.replace(ref, cost=dataclasses.replace(ref.cost, moves=tuple(every)))
    warned = approach_warnings({"reference": part, "full_lp": none, "sway": pred.approaches[
        "sway"]})
    assert len(warned) == 2
    assert warned[0].startswith("reference: 2 of") and "feasible moves only" in warned[0]
    assert warned[1].startswith("full_lp: infeasible on every move") and np.isnan(none.peak)
    assert part.peak == max(m.max_ratio for m in some if not m.infeasible)


def _springs(kind: str) -> Springs:
    k = np.array([3.2, 3.9, 4.6, 4.1, 3.5, 4.8]) * KGF_N * 1e3
    return {"uniform": Springs.uniform(6), "per_foot": Springs.create(6, 0.7 * k, 0.8 * k, k),
            "two_stage": Springs.tweel(6)}[kind]


@pytest.mark.parametrize("kind", ["uniform", "per_foot", "two_stage"])
def test_every_approach_with_a_springs_file(athlete: Robot, tmp_path: Path, kind: str) -> None:
    """Through the springs file (docs/formats.md): every approach feasible on every move,
    costed at the pose after sag with balanced forces; the tangential LP keeps the springs'
    normal forces.
    (The sway SQP does not use the springs: one sway approach stands for the three.)"""
    path = tmp_path / "springs.toml"
    path.write_text(springs_file_text(_springs(kind)))
    springs = read_springs_file(path, 6).springs
    sc = dataclasses.replace(SHORT, distance_m=0.8, springs=springs, with_tolerances=False,
                             approaches=("reference", "tangential_lp", "full_lp",
                                         "sway_tangential_lp"))
    got = predict(athlete, sc)
    heavy = athlete.with_payload(got.scenario.payload)
    assert not got.warnings
    for name, a in got.approaches.items():
        _check_forces(heavy, a, sc.mu_s if name.endswith("lp") else None)
    ref, tlp = got.approaches["reference"], got.approaches["tangential_lp"]
    base = np.array([m.goal.base_pose for m in ref.plan.moves])
    q = np.array([m.goal.q_rad for m in ref.plan.moves])
    loaded = np.array([m.goal.lift_m <= 0 for m in ref.plan.moves])
    sag = pose_statics(heavy, base, q, springs=springs, lift_m=np.where(loaded, 0.0, np.inf))
    rigid = pose_statics(heavy, base, q, springs=springs, lift_m=np.where(loaded, 0.0, np.inf),
                         at_sagged_pose=False)
    np.testing.assert_allclose([m.max_ratio for m in ref.cost.moves], sag.max_ratio, atol=1e-9)
    np.testing.assert_allclose([m.base_pose for m in ref.cost.moves], sag.base_pose_used,
                               atol=1e-12)
    assert np.abs(sag.max_ratio - rigid.max_ratio).max() > 1e-3  # the sag matters
    assert np.all(sag.base_pose_used[:, 2] < base[:, 2] - 0.02)  # centimetres of sag
    for m, fs in zip(tlp.cost.moves, sag.forces_world_n, strict=True):
        np.testing.assert_allclose(m.forces_world_n[m.loaded, 2], fs[m.loaded, 2], rtol=1e-9)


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


def test_cli_default_payload_mirrors_the_library() -> None:
    from pipeline.cli import cmd_predict

    assert cmd_predict.DEFAULT_PAYLOAD_KG == DEMO_PAYLOAD_KG
    assert cmd_predict.APPROACH_NAMES == APPROACHES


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
    printed = capsys.readouterr().out
    assert "reference" in printed and "thesis %" not in printed  # not the thesis scenario
    assert "192 kg is calibrated" in printed  # the default payload says what it is
    doc = json.loads((out / "prediction.json").read_text())
    assert doc["thesis_scenario"] is False and doc["thesis_peaks"] is None
    assert "calibrated" in doc["payload_note"] and doc["payload_kg"] == DEMO_PAYLOAD_KG
    # a second run into the same directory is refused (nothing touched) unless --overwrite
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    code = main(["predict", "-o", str(out), "--distance", "0.8", "--approaches", "reference",
                 "--workers", "1", "--no-plots"])
    assert code == 1 and "--overwrite" in capsys.readouterr().err
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
    code = main(["predict", "-o", str(out), "--distance", "0.8", "--approaches", "reference",
                 "--workers", "1", "--no-plots", "--overwrite"])
    assert code == 0
    assert {p.name for p in out.iterdir()} == {"prediction.json", "reference.csv",
                                               ".swaylab-output.json"}  # no stale files


def test_cli_springs_file_capacity_and_thesis_column(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture) -> None:
    springs = tmp_path / "springs.toml"
    springs.write_text(springs_file_text(_springs("per_foot")))
    out = tmp_path / "s"
    code = main(["predict", "-o", str(out), "--distance", "0.8", "--approaches",
                 "reference,tangential_lp", "--springs", str(springs), "--payload", "0",
                 "--capacity", "reference", "--workers", "1", "--no-plots",
                 "--no-tolerances"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    doc = json.loads((out / "prediction.json").read_text())
    assert doc["scenario"]["force_model"] == "springs"
    assert doc["scenario"]["costs_at_sagged_pose"] is True
    assert doc["approaches"]["tangential_lp"]["n_infeasible"] == 0
    cap = doc["payload_capacity"]["reference"]
    assert cap["converged"] and cap["peak_at_capacity"] == pytest.approx(1.0, abs=1e-3)
    assert f"payload capacity of reference: {cap['payload_kg']:.0f} kg" in captured.out
    assert "infeas" not in captured.out and "WARNING" not in captured.err


@pytest.mark.parametrize(("args", "match"), [
    (["--distance", "0"], "distance must be > 0"),
    (["--dofs", ""], "DOF subset is empty"),
    (["--approaches", "reference,magic"], "unknown or no approaches"),
    (["--mu-s", "-1"], "mu_s must be >= 0"),
    (["--step-length", "3"], "unreachable"),
    (["--contour-step", "0"], "--contour-step must be >= 1"),
    (["--springs", "missing.toml"], "cannot read springs file"),
    (["--capacity", "full_lp", "--approaches", "reference"], "--capacity"),
])
def test_cli_bad_input_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture,
                                   args: list[str], match: str) -> None:
    code = main(["predict", "-o", str(tmp_path / "x"), "--workers", "1", *args])
    err = capsys.readouterr().err
    assert code == (2 if match.startswith("--") else 1)  # usage errors exit 2
    assert match in err
    assert "Traceback" not in err
    assert not (tmp_path / "x").exists() and not list(tmp_path.iterdir())  # nothing written
