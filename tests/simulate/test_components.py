"""Unit tests of the simulator's parts: config validation, true springs and their files,
move interpolation and schedule, sidecar round trip and atomic writing, two-stage tires."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.fileio.errors import SpringsFileError
from pipeline.fileio.springs_file import read_springs_file, springs_to_json
from pipeline.robot.model import Robot
from pipeline.simulate.config import SimulationConfig
from pipeline.simulate.errors import SidecarError, SimulationConfigError
from pipeline.simulate.output import write_simulation
from pipeline.simulate.run import Simulation, simulate
from pipeline.simulate.springs_truth import true_springs
from pipeline.simulate.trajectory import min_jerk, schedule_plan, slerp
from pipeline.simulate.truth import read_truth, sidecar_paths
from pipeline.statics.springs import KGF_N, Springs
from tests.simulate._plans import tiny_plan


@pytest.mark.parametrize("bad", [{"encoder_noise_deg": -0.1}, {"joint_rate_hz": 0.0},
                                 {"imu_noise_deg": float("nan")}, {"seed": -1},
                                 {"joint_jitter_s": 0.01}, {"hold_s": "1"}])
def test_config_refuses_bad_values(bad: dict[str, object]) -> None:
    with pytest.raises(SimulationConfigError):
        SimulationConfig(**bad)  # type: ignore[arg-type]


def test_config_round_trips_through_its_dict() -> None:
    cfg = SimulationConfig(seed=4, imu_noise_deg=0.1)
    assert SimulationConfig(**json.loads(json.dumps(cfg.to_dict()))) == cfg


def test_true_springs_vary_per_foot_within_3_to_5_kgf_per_mm() -> None:
    s = true_springs(6, np.random.default_rng(0))
    for k in (s.k_xx_n_per_m, s.k_yy_n_per_m, s.k_zz_n_per_m):
        kgf_mm = k / (KGF_N * 1000)
        assert np.all((kgf_mm >= 3.0) & (kgf_mm <= 5.0)) and np.ptp(kgf_mm) > 0.3
    assert s.model == "linear"
    flat = true_springs(6, np.random.default_rng(0), spread=0.0)
    np.testing.assert_allclose(flat.k_zz_n_per_m, 4 * KGF_N * 1000)
    tw = true_springs(6, np.random.default_rng(0), model="tweel", spread=0.1)
    assert tw.model == "two_stage" and tw.f_break_n is not None
    assert np.all(tw.k_zz2_n_per_m > 4 * tw.k_zz_n_per_m)  # type: ignore[operator]
    with pytest.raises(SimulationConfigError):
        true_springs(6, np.random.default_rng(0), model="solid")


def test_springs_file_round_trip_and_errors(tmp_path: Path) -> None:
    s = true_springs(6, np.random.default_rng(1), model="tweel")
    path = tmp_path / "s.json"
    path.write_text(json.dumps(springs_to_json(s)))
    back = read_springs_file(path, 6).springs
    np.testing.assert_array_equal(back.k_zz2_n_per_m, s.k_zz2_n_per_m)  # type: ignore[arg-type]
    # a truth.json is a springs file too, and its older spelling of the model an alias
    old = {**springs_to_json(s), "model": "two-stage"}
    path.write_text(json.dumps({"springs": old, "seed": 0}))
    back = read_springs_file(path, 6).springs
    np.testing.assert_array_equal(back.k_xx_n_per_m, s.k_xx_n_per_m)
    assert back.model == "two_stage"
    for text, needle in (("{", "not valid JSON"), ('{"k_xx": 1}', "needs k_zz"),
                         ('{"k_xx": 1, "k_yy": 1, "k_zz": [1, 2]}', "per leg|6")):
        path.write_text(text)
        with pytest.raises(SpringsFileError, match=needle):
            read_springs_file(path, 6)
    with pytest.raises(SpringsFileError, match="cannot read"):
        read_springs_file(tmp_path / "none.json", 6)


def test_min_jerk_and_slerp() -> None:
    u = np.linspace(0, 1, 101)
    s = min_jerk(u)
    assert s[0] == 0 and s[-1] == 1 and np.all(np.diff(s) >= 0)
    assert abs(min_jerk(np.array([0.5]))[0] - 0.5) < 1e-12
    q0 = Rotation.from_euler("z", 0.0).as_quat()
    q1 = Rotation.from_euler("z", 0.4).as_quat()
    mid = slerp(np.tile(q0, (3, 1)), np.tile(-q1, (3, 1)), np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(Rotation.from_quat(mid).as_euler("xyz")[:, 2], [0, 0.2, 0.4],
                               atol=1e-12)


def test_schedule_times_and_still_windows(athlete: Robot) -> None:
    cfg = SimulationConfig(hold_s=0.5, initial_hold_s=1.0, final_hold_s=2.0)
    sched = schedule_plan(tiny_plan(athlete), cfg)
    starts = [tm.t_start for tm in sched.moves]
    ends = [tm.t_end for tm in sched.moves]
    assert starts[0] == 1.0 and ends[0] == 1.0 + cfg.lift_s
    assert np.allclose(np.array(starts[1:]) - np.array(ends[:-1]), 0.5)
    assert np.isclose(sched.duration_s, ends[-1] + 2.0)
    windows = sched.still_windows()
    assert len(windows) == 5 and windows[0] == (0.0, 1.0)
    assert sched.is_still(np.array([0.5, starts[1] + 0.1, sched.duration_s])).tolist() == [
        True, False, True]


def test_sidecar_round_trip_and_atomic_refusal(short_sim: Simulation, tmp_path: Path) -> None:
    log, npz, js = write_simulation(short_sim, tmp_path / "w.mcap", "mcap")
    truth, meta = read_truth(npz)
    np.testing.assert_array_equal(truth.base_pose, short_sim.truth.base_pose)
    assert meta["format"] == "mcap" and meta["log_name"] == "w.mcap"
    # a second write without overwrite is refused and changes nothing
    before = {p.name: p.read_bytes() for p in (log, npz, js)}
    with pytest.raises(Exception, match="exists"):
        write_simulation(short_sim, tmp_path / "w.mcap", "mcap")
    assert {p.name: p.read_bytes() for p in (log, npz, js)} == before
    # overwrite replaces all three, and no temporary file is left behind
    write_simulation(short_sim, tmp_path / "w.mcap", "mcap", overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.mcap", "w.truth.json",
                                                          "w.truth.npz"]
    with pytest.raises(SidecarError):
        read_truth(tmp_path / "other.mcap")


def test_failed_log_write_leaves_nothing(short_sim: Simulation, tmp_path: Path) -> None:
    with pytest.raises(SimulationConfigError):
        write_simulation(short_sim, tmp_path / "w.mcap", "hdf5")
    (tmp_path / "w_ros2").mkdir()  # the bag directory exists: the log writer refuses
    with pytest.raises(Exception, match="exists"):
        write_simulation(short_sim, tmp_path / "w_ros2", "ros2")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w_ros2"]
    for p in sidecar_paths(tmp_path / "w_ros2"):
        assert not p.exists()


def test_two_stage_tweels_and_payload(athlete: Robot) -> None:
    """Tweel forces follow the two-stage law of the springs; a payload adds to the load."""
    tw = Springs.tweel(6)
    heavy = athlete.with_payload(300.0)
    sim = simulate(heavy, tiny_plan(heavy), tw, SimulationConfig(seed=2))
    fz = sim.truth.forces[..., 2]
    np.testing.assert_allclose(fz.sum(axis=1), heavy.weight_n, rtol=1e-8)
    np.testing.assert_allclose(tw.vertical_force(sim.physics.compliant.compression_m)[0], fz,
                               atol=1e-6)
    assert sim.meta["payload_kg"] == 300.0 and sim.meta["springs"]["model"] == "two_stage"
    assert "k_zz2" in sim.meta["springs"] and "f_break_n" in sim.meta["springs"]


def test_joint_limits_saturate_small_overruns_and_refuse_large_ones(athlete: Robot) -> None:
    import dataclasses

    from pipeline.robot.poses import driving_pose, symmetric_footprint
    from pipeline.simulate.errors import PlanExecutionError
    from pipeline.simulate.trajectory import _saturating_ik

    base, q0 = driving_pose(athlete)
    feet = symmetric_footprint(athlete)[None]
    q_max = athlete.q_max_rad.copy()
    q_max[1] = q0[1] - np.deg2rad(0.2)  # leg 1 hip pitch limit just below the pose's angle
    tight = dataclasses.replace(athlete, q_max_rad=q_max)
    q, over = _saturating_ik(tight, base[None], feet, q0)
    assert q[0, 1] == q_max[1]
    np.testing.assert_allclose(np.rad2deg(over), [0.2], atol=1e-9)
    np.testing.assert_allclose(q[0, 6:], q0[6:], atol=1e-12)
    q_max[1] = q0[1] - np.deg2rad(5.0)
    with pytest.raises(PlanExecutionError, match="widened by 1 deg"):
        _saturating_ik(dataclasses.replace(athlete, q_max_rad=q_max), base[None], feet, q0)
    q, over = _saturating_ik(athlete, base[None], feet, q0)
    assert over[0] == 0 and np.allclose(q[0], q0)


def test_joint_jumps_are_recorded_or_refused(athlete: Robot, springs: Springs) -> None:
    """A plan whose consecutive waypoints disagree on a joint (here leg 1's ankle roll, which
    the IK keeps at its reference) makes the executed joints jump: recorded by default,
    refused with strict_continuity."""
    import dataclasses

    from pipeline.gait.skeleton import Waypoint
    from pipeline.simulate.errors import PlanExecutionError

    plan = tiny_plan(athlete)
    m1 = plan.moves[1]
    q = m1.start.q_rad.copy()
    q[5] += 1.5
    start = Waypoint(base_pose=m1.start.base_pose, q_rad=q,
                     contacts_world_m=m1.start.contacts_world_m, lift_m=m1.start.lift_m)
    bad = dataclasses.replace(plan, moves=(plan.moves[0], dataclasses.replace(m1, start=start),
                                           *plan.moves[2:]))
    sim = simulate(athlete, bad, springs, SimulationConfig(seed=1))
    events = sim.meta["ik_branch_switches"]
    assert len(events) == 1
    ev = events[0]
    assert ev["joint"] == "leg1_ankle_roll" and ev["move"] == 1 and ev["label"] == "→1"
    # the whole offset appears between the last still sample and the first of the move
    assert np.rad2deg(1.5) - 1.0 < ev["max_jump_deg"] <= np.rad2deg(1.5) + 1e-9
    with pytest.raises(PlanExecutionError, match="leg1_ankle_roll jumps"):
        simulate(athlete, bad, springs, SimulationConfig(seed=1, strict_continuity=True))
    # the well-formed plans have none
    assert simulate(athlete, plan, springs, SimulationConfig(seed=1)).meta[
        "ik_branch_switches"] == []
