"""The sag-compensating gait (thesis §7.3-7.4): the compensated plan holds the chassis where
the standing robot sagged to (the spring-mass solution at every waypoint, independent of the
fixed point that made it); a lift's state before the levelling is the held start sagged by the
lifted foot's load, joints unchanged; on the thesis scenario (192 kg, 4 kgf/mm) the thesis'
ordering (compensating reference saturates at a lift, on a leg next to the lifted one;
compensating sway completes); the simulator executes it (the chassis dips while the foot
unloads and is back at the held pose for the swing; its torques reach the predicted
before-levelling cost) and the estimator tells the modes apart from the logs alone."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.estimate.sagmode import walk_modes
from pipeline.gait import plan_reference_gait
from pipeline.gait.evaluate import evaluate_plan, plan_geometry
from pipeline.gait.output import write_prediction
from pipeline.gait.predict import Prediction, Scenario, predict
from pipeline.gait.sagcomp import before_levelling_plan, compensate_plan, worst_state_cost
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import default_robot
from pipeline.simulate import SimulationConfig, first_steps, true_springs
from pipeline.simulate.run import physics
from pipeline.simulate.trajectory import schedule_plan
from pipeline.statics.pose import pose_statics
from pipeline.statics.springs import Springs
from tests._support import assert_levelled_after_each_lift, brakes_and_compensating_logs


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


def test_before_levelling_state_is_the_held_start_sagged_by_the_lift() -> None:
    robot = default_robot(192.0)
    plan = first_steps(plan_reference_gait(robot, distance_m=5.0), 2)
    springs = Springs.uniform(robot.n_legs)
    comp, _ = compensate_plan(robot, plan, springs)
    before = before_levelling_plan(robot, comp)
    held = plan_geometry(robot, comp, springs).base_pose_used
    sagged = dict(zip((b.index for b in before.moves),
                      plan_geometry(robot, before, springs).base_pose_used, strict=True))
    lifts = {b.index: b for b in before.moves}
    assert sorted(lifts) == [m.index for m in comp.moves if m.kind == "lift"]
    for i, m in enumerate(comp.moves):
        if m.kind != "lift":
            continue
        b = lifts[m.index]
        assert m.leg is not None and b.start is m.start
        planted = np.ones(robot.n_joints, bool)
        planted[robot.leg_slice(m.leg)] = False
        np.testing.assert_array_equal(b.goal.q_rad[planted], m.start.q_rad[planted])
        lk = leg_kinematics(robot, b.goal.base_pose[None], b.goal.q_rad[None])
        np.testing.assert_allclose(lk.contact_world_m[0, m.leg - 1],
                                   m.goal.contacts_world_m[m.leg - 1], atol=1e-9)
        # the levelled goal is held level; before levelling it has sagged and tilted
        assert held[i, 2] - sagged[m.index][2] > 5e-3
        tilt = Rotation.from_quat(sagged[m.index][3:]).magnitude()
        assert tilt > 5e-3 and Rotation.from_quat(held[i, 3:]).magnitude() < 1e-8


def test_a_lift_its_leg_cannot_reach_before_levelling_is_infeasible() -> None:
    robot = default_robot(192.0)
    springs = Springs.uniform(robot.n_legs)
    comp, _ = compensate_plan(robot, first_steps(plan_reference_gait(robot, distance_m=5.0), 2),
                              springs)
    m0 = comp.moves[0]
    assert m0.kind == "lift" and m0.leg is not None
    far = m0.goal.contacts_world_m.copy()
    far[m0.leg - 1, :2] += 5.0  # beyond any leg's reach
    bad = dataclasses.replace(comp, moves=(dataclasses.replace(
        m0, goal=dataclasses.replace(m0.goal, contacts_world_m=far)), *comp.moves[1:]))
    before = before_levelling_plan(robot, bad)
    lifts = [m.index for m in comp.moves if m.kind == "lift"]
    assert [m.index for m in before.moves] == lifts[1:]
    held = evaluate_plan(robot, comp, "springs", springs=springs, with_tolerances=False)
    cost = worst_state_cost(held, evaluate_plan(robot, before, "springs", springs=springs,
                                                with_tolerances=False))
    assert cost.moves[0].infeasible and "cannot reach" in cost.moves[0].reason
    assert not any(m.infeasible for m in cost.moves[1:])


@pytest.fixture(scope="module")
def thesis_prediction() -> Prediction:
    return predict(default_robot(), Scenario(sag_compensation=True, workers=1,
                                             approaches=("reference", "sway"),
                                             with_tolerances=False))


@pytest.fixture(scope="module")
def thesis(thesis_prediction: Prediction) -> dict:
    return thesis_prediction.approaches


def test_thesis_ordering_compensating_reference_saturates_sway_completes(thesis: dict) -> None:
    # the thesis scenario (5 m out face 1, 192 kg, 4 kgf/mm): Figs. 7.4 and 7.7
    ref, sway = thesis["reference"], thesis["sway"]
    assert not any(m.infeasible for m in ref.cost.moves + sway.cost.moves)
    assert ref.peak > 1.0 > sway.peak
    pm = ref.cost.peak_move
    assert pm.kind == "lift" and pm.extra["sag_compensation"]["state"] == "before_levelling"
    # "one of the adjacent legs has saturated in the process of leveling the chassis" (§7.3)
    leg = int(pm.critical_joint.split("_")[0].removeprefix("leg"))
    assert (leg - pm.leg) % 6 in (1, 5)
    # levelled, the same walk would not saturate: the overload is the transient's
    assert pm.extra["sag_compensation"]["levelled_max_ratio"] < 1.0
    assert max(m.extra["sag_compensation"]["levelled_max_ratio"] for m in ref.cost.moves
               if m.kind == "lift") < 1.0


def test_prediction_json_gives_both_states_of_every_lift(thesis_prediction: Prediction,
                                                         tmp_path: Path) -> None:
    import json

    write_prediction(thesis_prediction, tmp_path)
    doc = json.loads((tmp_path / "prediction.json").read_text(encoding="utf-8"))
    assert doc["scenario"]["sag_compensation"] is True
    for name in ("reference", "sway"):
        lifts = [m for m in doc["approaches"][name]["moves"] if m["kind"] == "lift"]
        assert lifts
        for m in lifts:
            sc = m["sag_compensation"]
            assert m["max_ratio"] == max(sc["levelled_max_ratio"],
                                         sc["before_levelling_max_ratio"])
            assert sc["state"] == ("before_levelling" if sc["before_levelling_max_ratio"]
                                   > sc["levelled_max_ratio"] else "levelled")
        assert all("sag_compensation" not in m for m in doc["approaches"][name]["moves"]
                   if m["kind"] != "lift")


def test_simulated_lift_reaches_the_predicted_before_levelling_cost() -> None:
    robot = default_robot(192.0)
    plan = first_steps(plan_reference_gait(robot, distance_m=5.0), 1)
    springs = Springs.uniform(robot.n_legs)
    comp, _ = compensate_plan(robot, plan, springs)
    before = evaluate_plan(robot, before_levelling_plan(robot, comp), "springs",
                           springs=springs, with_tolerances=False)
    cfg = SimulationConfig(sag_compensation=True)
    schedule = schedule_plan(plan, cfg)
    tm = next(tm for tm in schedule.moves if tm.move.kind == "lift")
    st = physics(robot, schedule, springs, np.linspace(tm.t_start, tm.t_end, 801), cfg)
    assert tm.move.leg is not None
    planted = np.ones(robot.n_joints, bool)
    planted[robot.leg_slice(tm.move.leg)] = False
    sim_peak = np.abs(st.tau_ratio[:, planted]).max()
    predicted = next(m.max_ratio for m in before.moves if m.index == tm.move.index)
    assert predicted - 0.005 < sim_peak < predicted + 1e-3


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict:
    robot = default_robot()
    plan = first_steps(plan_reference_gait(robot, distance_m=1.0), 2)
    springs = true_springs(robot.n_legs, np.random.default_rng(2))
    return brakes_and_compensating_logs(robot, plan, springs,
                                        Path(tmp_path_factory.mktemp("sagcomp")))


def test_simulator_executes_the_compensation(logs: dict) -> None:
    assert assert_levelled_after_each_lift(logs[True][0], min_dip_m=5e-3) > 0


def test_estimator_recognises_the_mode(logs: dict) -> None:
    brakes, comp = walk_modes(logs[False][1]), walk_modes(logs[True][1])
    assert [w["mode"] for w in brakes] == ["brakes"]
    assert [w["mode"] for w in comp] == ["sag_compensating"]
    assert brakes[0]["max_dz_m"] > 5e-3  # the brakes let the chassis sag ~11 mm a lift
    assert comp[0]["max_dz_m"] < 1e-3 and comp[0]["max_tilt_rad"] < 1e-3
    assert comp[0]["max_dip_m"] > 5e-3  # the levelling lags the unloading foot


def test_estimate_json_reports_the_mode_per_walk(logs: dict, tmp_path: Path) -> None:
    import json

    from pipeline.estimate.files import write_estimate

    write_estimate(logs[True][1], tmp_path / "e")
    doc = json.loads((tmp_path / "e" / "estimate.json").read_text(encoding="utf-8"))
    assert [w["mode"] for w in doc["walk_modes"]] == ["sag_compensating"]
