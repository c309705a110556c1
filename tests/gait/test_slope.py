"""Slopes (thesis §3.3.2, §7.5.4): the batched NESM against hand-computed stances, the plan
placed on an inclined plane (footfalls on it, FK reaching the targets, the chassis level or
parallel), statics there (sum F = W, friction needed tan A for vertical forces), the 10 deg
NESM optimum against the thesis' 0.22 m, the 14 deg downhill legs at full extension, sway on
7 deg, and the bad slopes' one line."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from pipeline.cli.main import main
from pipeline.gait.errors import SlopeError
from pipeline.gait.evaluate import evaluate_plan
from pipeline.gait.nesm import nesm_batch
from pipeline.gait.nesmopt import nesm_optimum_shift
from pipeline.gait.reference import plan_reference_gait
from pipeline.gait.skeleton import GaitPlan
from pipeline.gait.slope import (
    Slope,
    SlopePlan,
    leg_margins,
    place_on_slope,
    slope_mu_needed,
)
from pipeline.gait.stability import nesm
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot, default_robot


@pytest.fixture(scope="module")
def robot() -> Robot:
    return default_robot(192.0)


@pytest.fixture(scope="module")
def flat(robot: Robot) -> GaitPlan:
    return plan_reference_gait(robot, distance_m=1.0)


@pytest.fixture(scope="module")
def on7(robot: Robot, flat: GaitPlan) -> SlopePlan:
    return place_on_slope(robot, flat, Slope.from_degrees(7.0))


def test_nesm_hand_computed_square_and_slope() -> None:
    # flat square +-1 m, CoM 1 m up: every edge dh = sqrt(2) - 1 (R = (1, 0, -1), theta 45 deg)
    sq = np.array([[1, 1, 0], [-1, 1, 0], [-1, -1, 0], [1, -1, 0]], float)
    assert nesm_batch(sq, np.ones(4, bool), np.array([0, 0, 1.0]))[0] == pytest.approx(
        math.sqrt(2) - 1, abs=1e-12)
    # a 2 x 1 m rectangle on a slope z = x / 2, CoM (0, 0, 1): the side edges are inclined
    # (L = (2, 0, 1)); the CoM circles the axis through (0.4, +-0.5, 0.2) at radius
    # sqrt(1.05), its top at 0.2 + sqrt(1.05) cos(gamma), cos(gamma) = 2 / sqrt(5): the rise is
    # 0.2 + sqrt(1.05) * 2 / sqrt(5) - 1 = 0.1165 m, below the downhill edge's
    # sqrt(1 + 1.5^2) - 1.5 = 0.3028 m
    t = 0.5
    rect = np.array([[1, 0.5, t], [-1, 0.5, -t], [-1, -0.5, -t], [1, -0.5, t]], float)
    expect = 0.2 + math.sqrt(1.05) * 2 / math.sqrt(5) - 1.0
    got = nesm_batch(rect[None], np.ones((1, 4), bool), np.array([[0, 0, 1.0]]))
    assert got[0] == pytest.approx(expect, abs=1e-12)
    # the long sides removed (only the uphill and downhill feet, +-1 m in y): the downhill edge
    wide = np.array([[1, 2, t], [-1, 2, -t], [-1, -2, -t], [1, -2, t]], float)
    assert nesm_batch(wide, np.ones(4, bool), np.array([0, 0, 1.0]))[0] == pytest.approx(
        math.sqrt(1 + 1.5 ** 2) - 1.5, abs=1e-12)


def test_nesm_batch_matches_per_pose_and_signs() -> None:
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(200, 6, 3)) * [1.0, 1.0, 0.2]
    loaded = rng.random((200, 6)) > 0.25
    com = rng.normal(size=(200, 3)) * [0.3, 0.3, 0.1] + [0, 0, 1.0]
    got = nesm_batch(pts, loaded, com)
    ref = np.array([nesm(p, m, c) for p, m, c in zip(pts, loaded, com, strict=True)])
    np.testing.assert_allclose(got, ref, atol=1e-9)
    # a CoM outside the polygon has tipped: negative; two feet: no polygon
    sq = np.array([[1, 1, 0], [-1, 1, 0], [-1, -1, 0], [1, -1, 0]], float)
    assert nesm_batch(sq, np.ones(4, bool), np.array([1.5, 0, 1.0]))[0] < 0
    assert nesm_batch(sq, np.array([1, 1, 0, 0], bool), np.array([0, 0, 1.0]))[0] == -np.inf


def test_plan_on_slope_geometry(robot: Robot, flat: GaitPlan, on7: SlopePlan) -> None:
    sl = on7.slope
    assert not on7.unreachable.any()  # 7 deg is walkable with a level chassis (§7.5.4)
    wps = on7.plan.waypoints()
    c = np.array([w.contacts_world_m for w in wps])
    lift = np.array([w.lift_m for w in wps])
    base = np.array([w.base_pose for w in wps])
    q = np.array([w.q_rad for w in wps])
    # planted feet on the plane, lifted ones their lift height above it
    np.testing.assert_allclose(c[..., 2] - sl.height_m(c), lift, atol=1e-12)
    # the chassis level, lowered by body_drop_m from its commanded height above the ground
    np.testing.assert_allclose(base[:, 3:5], 0.0, atol=1e-12)
    flat_base = np.array([w.base_pose for w in flat.waypoints()])
    np.testing.assert_allclose(base[:, 2], flat_base[:, 2] + sl.height_m(flat_base[:, :3])
                               - on7.body_drop_m, atol=1e-12)
    assert on7.body_drop_m > 0  # the downhill legs must reach further down
    # the IK's angles put every contact on its target (forward kinematics)
    kin = leg_kinematics(robot, base, q, jacobians=False, gravity=False)
    np.testing.assert_allclose(kin.contact_world_m, c, atol=1e-9)
    reach, limit = leg_margins(robot, base, q, c)
    assert (reach >= -1e-9).all() and (limit >= -1e-9).all()


def test_parallel_chassis_normal_and_statics(robot: Robot, flat: GaitPlan) -> None:
    sp = place_on_slope(robot, flat, Slope.from_degrees(7.0, 90.0, "parallel"))
    from scipy.spatial.transform import Rotation

    z_body = Rotation.from_quat(sp.plan.moves[0].start.base_pose[3:]).apply([0, 0, 1.0])
    np.testing.assert_allclose(z_body, sp.slope.normal, atol=1e-12)
    np.testing.assert_allclose(sp.slope.normal, [0, -math.sin(math.radians(7)),
                                                 math.cos(math.radians(7))], atol=1e-12)
    cost = evaluate_plan(robot, sp.plan, with_tolerances=False)
    ok = [m for i, m in enumerate(cost.moves) if not sp.unreachable[i + 1].any()]
    forces = np.array([m.forces_world_n for m in ok])
    np.testing.assert_allclose(forces.sum(axis=1), np.tile([0, 0, robot.weight_n],
                                                          (len(ok), 1)), atol=1e-6)
    loaded = np.array([m.loaded for m in ok])
    mu = slope_mu_needed(forces, loaded, sp.slope)
    # the same in the slope's frame (forces rotated by R^T: the ground's normal is its z)
    f_s = forces @ sp.slope.rotation()
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.hypot(f_s[..., 0], f_s[..., 1]) / f_s[..., 2]
    np.testing.assert_allclose(mu, np.where(loaded, ratio, -np.inf).max(axis=1), atol=1e-9)
    # holding W on the slope takes sum |f_t| >= W sin A against sum f_n = W cos A
    assert (mu >= math.tan(math.radians(7)) - 1e-9).all()


def test_nesm_optimum_10deg_thesis(robot: Robot, flat: GaitPlan) -> None:
    sp = place_on_slope(robot, flat, Slope.from_degrees(10.0))
    opt = nesm_optimum_shift(robot, sp.slope, sp.plan.moves[0].start)
    # Fig. 3.4: the NESM is maximised by shifting the body 0.22 m uphill (+x here)
    assert opt.shift_xy_m[0] == pytest.approx(0.22, abs=0.05)
    assert abs(opt.shift_xy_m[1]) < 0.01
    assert opt.nesm_optimum_m > opt.nesm_start_m > 0


def test_14deg_level_downhill_legs_at_full_extension(robot: Robot, flat: GaitPlan) -> None:
    sp = place_on_slope(robot, flat, Slope.from_degrees(14.0))
    hips_x = robot.placement_pos_m[:, 0, 0]
    downhill = set((np.flatnonzero(hips_x < -0.1) + 1).tolist())
    beyond = set((np.flatnonzero(sp.unreachable.any(axis=0)) + 1).tolist())
    wps = sp.plan.waypoints()
    reach, _ = leg_margins(robot, np.array([w.base_pose for w in wps]),
                           np.array([w.q_rad for w in wps]),
                           np.array([w.contacts_world_m for w in wps]))
    at_full = set((np.flatnonzero((reach < 0.01).any(axis=0)) + 1).tolist())
    assert downhill == {3, 4} and downhill <= at_full and downhill <= beyond


def test_cli_slope_7deg_sway_lowers_peak(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "s"
    code = main(["predict", "-o", str(out), "--slope-deg", "7", "--distance", "1.0",
                 "--approaches", "reference,sway", "--workers", "1", "--no-tolerances",
                 "--no-plots"])
    assert code == 0
    doc = json.loads((out / "prediction.json").read_text())
    assert doc["slope"]["angle_deg"] == pytest.approx(7.0)
    shift = doc["nesm_optimum_shift_m"]
    assert len(shift) == 2 and shift[0] > 0  # uphill
    apps = doc["approaches"]
    assert apps["sway"]["peak_ratio"] < apps["reference"]["peak_ratio"]
    mv = doc["slope"]["approaches"]["reference"]["moves"][0]
    assert len(mv["reach_margin_m"]) == 6 and mv["mu_needed_slope"] >= math.tan(
        math.radians(7)) - 1e-9
    assert "slope 7 deg" in capsys.readouterr().out


@pytest.mark.parametrize("args", [["--slope-deg", "60"], ["--slope-deg", "nan"],
                                  ["--slope-deg", "40", "--chassis", "parallel"]])
def test_cli_bad_slope_one_line(tmp_path: Path, capsys: pytest.CaptureFixture,
                                args: list[str]) -> None:
    out = tmp_path / "bad"
    code = main(["predict", "-o", str(out), "--distance", "1.0", "--approaches", "reference",
                 "--workers", "1", "--no-plots", *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0 and not out.exists()
    assert len(err) == 1 and "slope" in err[0] and "Traceback" not in err[0]


def test_slope_errors_typed() -> None:
    with pytest.raises(SlopeError, match="outside"):
        Slope.from_degrees(60.0)
    with pytest.raises(SlopeError, match="finite"):
        Slope.from_degrees(float("nan"))
    with pytest.raises(SlopeError, match="chassis"):
        Slope.from_degrees(5.0, 0.0, "tilted")


@pytest.mark.parametrize("slope", ["-5", "60", "inf"])
def test_simulate_bad_slope_one_line_before_any_work(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture,
                                                     slope: str) -> None:
    out = tmp_path / "walk.mcap"
    code = main(["simulate", "-o", str(out), "--steps", "1", "--slope-deg", slope])
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0 and not out.exists() and not list(tmp_path.iterdir())
    assert len(err) == 1 and "slope" in err[0] and "Traceback" not in err[0]
