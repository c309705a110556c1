"""The shipped ATHLETE model carries the facts of docs/conventions.md; bad input refused."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.errors import InputValueError, RobotModelError
from pipeline.robot.athlete import athlete_config_toml, athlete_urdf
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot, default_robot_file, load_robot, load_robot_file
from pipeline.robot.names import default_joint_names
from pipeline.robot.poses import driving_pose

PKG_DATA = Path(__file__).resolve().parents[2] / "pipeline" / "robot" / "data"
DATA = Path(__file__).parent / "data"


def test_shipped_files_are_the_generator_output(athlete: Robot) -> None:
    assert (PKG_DATA / "athlete.urdf").read_text() == athlete_urdf()
    _, q_drive = driving_pose(athlete)
    assert (PKG_DATA / "athlete.toml").read_text() == athlete_config_toml(tuple(q_drive[:6]))


def test_athlete_robot_file_stand_is_the_driving_pose(athlete: Robot) -> None:
    _, q_drive = driving_pose(athlete)
    np.testing.assert_allclose(athlete.stand_q_rad, q_drive, atol=1e-10)
    assert athlete.is_default and athlete.robot_file == default_robot_file()
    assert athlete.default_k_zz_n_m == pytest.approx(4.0 * 9.80665e3)
    assert athlete.imu_link == athlete.base_link == "chassis"
    assert athlete.foot_radius_m == athlete.wheel_radius_m
    again = load_robot_file(default_robot_file())
    assert not again.is_default and again.joint_names == athlete.joint_names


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
    u, t = _write(tmp_path, urdf, cut)  # three legs left
    with pytest.raises(RobotModelError, match=r"r\.toml must list at least 4 \[\[legs\]\]"):
        load_robot(u, t)
    u, t = _write(tmp_path, urdf, "[robot]\n")
    with pytest.raises(RobotModelError, match="at least 4"):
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


def _quad_with_arm(tmp_path: Path, fixed: str) -> tuple[Path, Path]:
    """The test quadruped with a two-joint arm on its trunk (on no leg), held by [fixed]."""
    urdf = (DATA / "quadruped.urdf").read_text()
    arm = """
  <link name="arm_link"><inertial><origin xyz="0.2 0 0" rpy="0 0 0"/><mass value="3.0"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/></inertial></link>
  <joint name="arm_yaw" type="revolute"><parent link="trunk"/><child link="arm_link"/>
    <origin xyz="0.1 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="50" velocity="1"/></joint>
  <link name="lidar"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1.0"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="lidar_spin" type="continuous"><parent link="trunk"/><child link="lidar"/>
    <origin xyz="-0.2 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
</robot>"""
    urdf = urdf[: urdf.rindex("</robot>")] + arm
    toml = (DATA / "quadruped.toml").read_text() + fixed
    return _write(tmp_path, urdf, toml)


def test_joints_on_no_leg_are_held_at_their_fixed_angles(tmp_path: Path) -> None:
    import pinocchio as pin

    u, t = _quad_with_arm(tmp_path, "\n[fixed]\narm_yaw = 1.2\nlidar_spin = 2.0\n")
    robot = load_robot(u, t)
    assert robot.n_joints == 12 and robot.model.nq == 7 + 12
    assert robot.fixed_q_rad == {"arm_yaw": 1.2, "lidar_spin": 2.0}
    full = pin.buildModelFromUrdf(str(u), pin.JointModelFreeFlyer())
    q = pin.neutral(full)
    q[full.idx_qs[full.getJointId("arm_yaw")]] = 1.2
    assert robot.total_mass_kg == pytest.approx(pin.computeTotalMass(full))
    com_full = pin.centerOfMass(full, full.createData(), q)
    # the chassis CoM of the reduced model carries the arm at 1.2 rad (legs at zero)
    legs = robot.link_mass_kg.sum()
    com_reduced = pin.centerOfMass(robot.model, robot.model.createData(), pin.neutral(robot.model))
    np.testing.assert_allclose(com_reduced, com_full, atol=1e-12)
    assert robot.base_mass_kg == pytest.approx(pin.computeTotalMass(full) - legs)


@pytest.mark.parametrize(("extra", "match"), [
    ("\n[fixed]\narm_yaw = 4.0\n", r"\[fixed\] arm_yaw = 4 is outside its URDF limits"),
    ("\n[fixed]\nnope = 1.0\n", r"\[fixed\] joint 'nope' of robot file .*r\.toml is not in URDF"),
    ("\n[fixed]\nlf_hfe = 1.0\n", r"\[fixed\] joint 'lf_hfe' .* is on a leg"),
    ("\n[log_names]\nLF_HFE = 'lf_hip'\n", r"\[log_names\] .* maps to \['lf_hip'\]"),
    ("\n[defaults]\nk_zz = -3\n", r"\[defaults\] k_zz in robot file .* must be >= 0"),
    ("\n[defaults]\nspring = 3\n", r"\[defaults\] .* unknown keys \['spring'\]"),
    ("\n[bogus]\n", r"unknown sections \['bogus'\]"),
])
def test_bad_robot_file_items_are_named(tmp_path: Path, extra: str, match: str) -> None:
    u, t = _quad_with_arm(tmp_path, extra)
    with pytest.raises(RobotModelError, match=match):
        load_robot(u, t)


def test_stand_outside_limits_and_relative_urdf(tmp_path: Path) -> None:
    urdf = (DATA / "quadruped.urdf").read_text()
    toml = (DATA / "quadruped.toml").read_text()
    (tmp_path / "q.urdf").write_text(urdf)
    (tmp_path / "q.toml").write_text('[robot]\nurdf = "q.urdf"\n' + toml.split("[robot]", 1)[1])
    robot = load_robot_file(tmp_path / "q.toml")
    assert robot.urdf_path == tmp_path / "q.urdf" and robot.robot_file == tmp_path / "q.toml"
    assert robot.stand_q_rad[robot.joint_names.index("lf_kfe")] == -1.4
    (tmp_path / "q.toml").write_text((tmp_path / "q.toml").read_text()
                                     .replace("lf_kfe = -1.4", "lf_kfe = 0.5"))
    with pytest.raises(RobotModelError, match=r"\[stand\] lf_kfe = 28.6 deg of robot file .*q\.toml"
                       r" is outside its limits"):
        load_robot_file(tmp_path / "q.toml")
    (tmp_path / "n.toml").write_text(toml)
    with pytest.raises(RobotModelError, match=r"n\.toml has no \[robot\] urdf"):
        load_robot_file(tmp_path / "n.toml")
    with pytest.raises(RobotModelError, match=r"robot file .*absent\.toml does not exist"):
        load_robot_file(tmp_path / "absent.toml")


def test_identity_names_files_not_paths_and_tells_robots_apart(athlete: Robot,
                                                               quadruped: Robot) -> None:
    import json

    from pipeline.robot.identity import robot_identity, same_robot

    ident = robot_identity(athlete)
    assert ident["robot_file"] == "athlete.toml" and ident["urdf"] == "athlete.urdf"
    assert ident["n_legs"] == 6 and ident["joints_per_leg"] == 6 and ident["default"]
    assert ident["mass_kg"] == pytest.approx(895.0)
    assert "/" not in json.dumps({k: v for k, v in ident.items() if k != "leg_names"})
    assert same_robot(ident, athlete) and same_robot(None, athlete)
    assert not same_robot(ident, quadruped) and not same_robot(None, quadruped)
    assert same_robot(robot_identity(quadruped), quadruped)


def test_a_urdf_the_parser_rejects_is_one_error_and_nothing_on_stderr(
        tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.urdf"
    bad.write_text('<robot name="x"><link name="a"/><joint name="j" type="revolute"><parent '
                   'link="a"/><child link="nolink"/><limit lower="-1" upper="1" effort="1" '
                   'velocity="1"/></joint></robot>')
    toml = (DATA / "quadruped.toml").read_text()
    (tmp_path / "r.toml").write_text(toml)
    with pytest.raises(RobotModelError, match=r"could not parse URDF .*bad\.urdf: .*nolink"):
        load_robot(bad, tmp_path / "r.toml")
    assert capfd.readouterr().err == ""
