"""The shipped ATHLETE model carries the facts of docs/conventions.md; bad input refused."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.errors import InputValueError, RobotModelError
from pipeline.robot.athlete import athlete_config_toml, athlete_urdf
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot, load_robot
from pipeline.robot.names import default_joint_names

PKG_DATA = Path(__file__).resolve().parents[2] / "pipeline" / "robot" / "data"
DATA = Path(__file__).parent / "data"


def test_shipped_files_are_the_generator_output() -> None:
    assert (PKG_DATA / "athlete.urdf").read_text() == athlete_urdf()
    assert (PKG_DATA / "athlete.toml").read_text() == athlete_config_toml()


def test_athlete_facts(athlete: Robot) -> None:
    assert athlete.joint_names == default_joint_names()
    assert athlete.n_legs == 6 and athlete.joints_per_leg == 6
    assert athlete.total_mass_kg == pytest.approx(895.0)
    assert athlete.base_mass_kg == pytest.approx(235.0)
    np.testing.assert_allclose(athlete.link_mass_kg.sum(axis=1), 110.0)
    # thesis Table 2.1, typed here independently of the generator
    table = {"hip_yaw": (-100, 220, 1530), "hip_pitch": (-90, 90, 1530),
             "knee_pitch": (-200, 155, 738), "knee_roll": (-115, 115, 497),
             "ankle_pitch": (-110, 110, 497), "ankle_roll": (-115, 115, 497)}
    for j, name in enumerate(athlete.joint_names):
        lo, hi, tau = table[name.split("_", 1)[1]]
        assert np.degrees(athlete.q_min_rad[j]) == pytest.approx(lo)
        assert np.degrees(athlete.q_max_rad[j]) == pytest.approx(hi)
        assert athlete.tau_max_nm[j] == tau
    assert athlete.wheel_radius_m == pytest.approx(0.242)
    # hips on a 1.229 m circle at 30 + 60 (i - 1) degrees, counter-clockwise
    hips = athlete.placement_pos_m[:, 0]
    np.testing.assert_allclose(np.hypot(hips[:, 0], hips[:, 1]), 1.229)
    az = np.degrees(np.arctan2(hips[:, 1], hips[:, 0])) % 360
    np.testing.assert_allclose(az, [30, 90, 150, 210, 270, 330])


def test_stretched_leg_reaches_documented_length(athlete: Robot) -> None:
    q = np.zeros(36)
    kin = leg_kinematics(athlete, np.array([0, 0, 0, 0, 0, 0, 1.0]), q)
    wheel = kin.foot_world_m[0, 0]
    assert np.hypot(wheel[0], wheel[1]) == pytest.approx(1.229 + 0.322 + 0.674 + 0.448 + 0.506)
    assert wheel[2] == pytest.approx(-0.330)


def _write(tmp: Path, urdf: str, toml: str) -> tuple[Path, Path]:
    (tmp / "r.urdf").write_text(urdf)
    (tmp / "r.toml").write_text(toml)
    return tmp / "r.urdf", tmp / "r.toml"


def test_missing_joint_frame_and_leg_are_named(tmp_path: Path) -> None:
    urdf = (DATA / "quadruped.urdf").read_text()
    toml = (DATA / "quadruped.toml").read_text()
    u, t = _write(tmp_path, urdf, toml.replace('"lf_kfe"', '"lf_knee"'))
    with pytest.raises(RobotModelError, match="'lf_knee' of leg 'lf' is not in URDF"):
        load_robot(u, t)
    u, t = _write(tmp_path, urdf, toml.replace('foot_frame = "rh_foot"', 'foot_frame = "rh_toe"'))
    with pytest.raises(RobotModelError, match="foot frame 'rh_toe' of leg 'rh'"):
        load_robot(u, t)
    cut = toml[: toml.rindex("[[legs]]")]
    u, t = _write(tmp_path, urdf, cut)
    with pytest.raises(RobotModelError, match=r"lh_haa.*belong to no leg"):
        load_robot(u, t)
    u, t = _write(tmp_path, urdf, "[robot]\n")
    with pytest.raises(RobotModelError, match="at least three"):
        load_robot(u, t)
    with pytest.raises(RobotModelError, match="does not exist"):
        load_robot(tmp_path / "nope.urdf", t)


def test_bad_numeric_input_is_refused(athlete: Robot) -> None:
    pose = np.array([0, 0, 2.0, 0, 0, 0, 1.0])
    q = np.zeros(36)
    q_nan = q.copy()
    q_nan[14] = np.nan
    with pytest.raises(InputValueError, match="leg3_knee_pitch"):
        leg_kinematics(athlete, pose, q_nan)
    with pytest.raises(InputValueError, match="zero-norm quaternion"):
        leg_kinematics(athlete, np.array([0, 0, 2.0, 0, 0, 0, 0]), q)
    with pytest.raises(InputValueError, match="NaN or inf"):
        leg_kinematics(athlete, np.array([0, 0, np.inf, 0, 0, 0, 1]), q)
    with pytest.raises(InputValueError, match=r"\(N, 36\)"):
        leg_kinematics(athlete, pose, np.zeros(35))
    with pytest.raises(RobotModelError, match="payload"):
        athlete.with_payload(-5)
