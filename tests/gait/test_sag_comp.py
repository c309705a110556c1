"""The sag-compensating gait (thesis §7.3-7.4): the compensated plan holds the chassis where
the standing robot sagged to (the spring-mass solution at every waypoint, independent of the
fixed point that made it), the thesis' ordering (compensating reference saturates,
compensating sway completes) on the thesis scenario's first steps at a payload between the
two capacities, the simulator executing it (truth chassis held while a foot lifts) and the
estimator telling the modes apart from the logs alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.estimate import estimate
from pipeline.estimate.sagmode import walk_modes
from pipeline.gait import plan_reference_gait
from pipeline.gait.evaluate import plan_geometry
from pipeline.gait.predict import Scenario, predict
from pipeline.gait.sagcomp import compensate_plan
from pipeline.ingest import ingest
from pipeline.logio import write_log
from pipeline.robot.model import default_robot
from pipeline.simulate import SimulationConfig, first_steps, simulate, true_springs
from pipeline.statics.pose import pose_statics
from pipeline.statics.springs import Springs


def test_compensated_plan_holds_the_standing_pose() -> None:
    robot = default_robot(192.0)
    plan = first_steps(plan_reference_gait(robot, distance_m=1.0), 2)
    springs = Springs.uniform(robot.n_legs)
    comp, err = compensate_plan(robot, plan, springs)
    assert err.max() < 1e-8
    w0 = plan.moves[0].start
    standing = pose_statics(robot, w0.base_pose, w0.q_rad[None], springs=springs,
                            lift_m=np.zeros((1, robot.n_legs))).base_pose_used[0]
    held = plan_geometry(robot, comp, springs).base_pose_used  # the brakes-open truth
    planned = np.array([m.goal.base_pose for m in plan.moves])
    np.testing.assert_allclose(held[:, :3] - planned[:, :3],
                               np.tile(standing[:3] - w0.base_pose[:3], (len(held), 1)),
                               atol=1e-8)
    np.testing.assert_allclose(held[:, 3:5], 0.0, atol=1e-8)  # level
    assert 0.02 < w0.base_pose[2] - standing[2] < 0.06  # ~37 mm at 4 kgf/mm
    # with the brakes closed the same plan sags by millimetres more while a foot is lifted
    sagged = plan_geometry(robot, plan, springs).base_pose_used
    assert np.abs(sagged[:, 2] - held[:, 2]).max() > 2e-3


def test_thesis_ordering_compensating_reference_saturates_sway_completes() -> None:
    # capacities of the compensating gaits on the thesis scenario (README): reference 269 kg,
    # sway 423 kg; between them the thesis' ordering (Figs. 7.4, 7.7)
    robot = default_robot()
    sc = Scenario(distance_m=1.0, payload_kg=320.0, sag_compensation=True,
                  approaches=("reference", "sway"), workers=1, with_tolerances=False)
    pred = predict(robot, sc)
    ref, sway = pred.approaches["reference"], pred.approaches["sway"]
    assert not any(m.infeasible for m in ref.cost.moves + sway.cost.moves)
    assert ref.peak > 1.0 > sway.peak


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict:
    robot = default_robot()
    plan = first_steps(plan_reference_gait(robot, distance_m=1.0), 2)
    springs = true_springs(robot.n_legs, np.random.default_rng(2))
    tmp = Path(tmp_path_factory.mktemp("sagcomp"))
    out = {}
    for comp in (False, True):
        cfg = SimulationConfig(seed=3, joint_rate_hz=20.0, imu_rate_hz=20.0,
                               sag_compensation=comp)
        sim = simulate(robot, plan, springs, cfg)
        path = write_log(sim.streams, tmp / f"w{int(comp)}.mcap", "mcap")
        out[comp] = (sim, estimate(ingest(path), robot, springs=springs))
    return out


def test_simulator_executes_the_compensation(logs: dict) -> None:
    sim, est = logs[True]
    pose = sim.truth.arrays()["base_pose"]
    lifting = [m for m in est.moves if m.kind == "lift"]
    assert lifting
    for m in lifting:
        rows = (sim.truth.arrays()["t"] >= m.t_start) & (sim.truth.arrays()["t"] <= m.t_end)
        assert np.ptp(pose[rows, 2]) < 1e-6
        up = Rotation.from_quat(pose[rows, 3:]).apply([0, 0, 1.0])
        assert np.arccos(np.clip(up[:, 2], -1, 1)).max() < 1e-6


def test_estimator_recognises_the_mode(logs: dict) -> None:
    brakes, comp = walk_modes(logs[False][1]), walk_modes(logs[True][1])
    assert [w["mode"] for w in brakes] == ["brakes"]
    assert [w["mode"] for w in comp] == ["sag_compensating"]
    assert brakes[0]["max_dz_m"] > 5e-3  # the brakes let the chassis sag ~11 mm a lift
    assert comp[0]["max_dz_m"] < 1e-3 and comp[0]["max_tilt_rad"] < 1e-3


def test_estimate_json_reports_the_mode_per_walk(logs: dict, tmp_path: Path) -> None:
    import json

    from pipeline.estimate.files import write_estimate

    write_estimate(logs[True][1], tmp_path / "e")
    doc = json.loads((tmp_path / "e" / "estimate.json").read_text(encoding="utf-8"))
    assert [w["mode"] for w in doc["walk_modes"]] == ["sag_compensating"]
