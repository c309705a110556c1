"""The robot model and kinematics on URDFs nobody on the team wrote (example-robot-data).

The URDFs are read from the installed ``example-robot-data`` distribution (the optional
``robots`` extra), never copied into the repository; our robot files for them are in
``tests/robot/robots/``. Each is checked against Pinocchio's own model of the *full* URDF
(every joint, the arm's at its ``[fixed]`` angle): total mass, foot contact points, contact
Jacobians, gravity torques and CoM at random joint angles within the limits.
"""

from __future__ import annotations

import importlib.metadata
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from pipeline.errors import RobotModelError
from pipeline.robot.kinematics import chunk_kernel, leg_kinematics
from pipeline.robot.model import Robot, load_robot_file

ROBOTS = Path(__file__).parent / "robots"
SHARE = "cmeel.prefix/share/example-robot-data/robots/"
PUBLIC = {
    "anymal_b": "anymal_b_simple_description/robots/anymal.urdf",
    "anymal_c": "anymal_c_simple_description/urdf/anymal.urdf",
    "hyq": "hyq_description/robots/hyq_no_sensors.urdf",
    "solo12": "solo_description/robots/solo12.urdf",
    "go1": "go1_description/urdf/go1.urdf",
    "go2": "go2_description/urdf/go2.urdf",
    "a1": "a1_description/urdf/a1.urdf",
    "anymal_b_kinova": "anymal_b_simple_description/robots/anymal-kinova.urdf",
}
TOL = 1e-9


def public_urdf(name: str) -> Path:
    """The installed URDF of robot ``name`` (skips when example-robot-data is missing)."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install '.[robots]')")
    path = Path(str(dist.locate_file(SHARE + PUBLIC[name])))
    if not path.is_file():
        pytest.skip(f"example-robot-data {dist.version} has no {PUBLIC[name]}")
    return path


def robot_file(tmp: Path, name: str, urdf: Path, text: str | None = None) -> Path:
    """Our robot file for ``name`` (or ``text``) written into ``tmp`` with its ``urdf`` the
    absolute path of the installed URDF."""
    text = (ROBOTS / f"{name}.toml").read_text() if text is None else text
    out = tmp / f"{name}.toml"
    out.write_text(re.sub(r'^urdf = ".*"$', f'urdf = "{urdf.as_posix()}"', text, count=1,
                          flags=re.M))
    return out


@pytest.fixture(scope="module")
def loaded(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Robot, Path]]:
    """Every public robot whose URDF is installed, loaded through its robot file."""
    tmp = tmp_path_factory.mktemp("robots")
    out = {}
    for name in PUBLIC:
        try:
            urdf = public_urdf(name)
        except pytest.skip.Exception:
            continue
        out[name] = (load_robot_file(robot_file(tmp, name, urdf)), urdf)
    if not out:
        pytest.skip("example-robot-data is not installed (pip install '.[robots]')")
    return out


def full_model(urdf: Path) -> Any:
    """Pinocchio's model of every joint of the URDF on a free-flyer root, gravity -9.81 z."""
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    model.gravity.linear = np.array([0.0, 0.0, -9.81])
    return model


def full_q(model: Any, robot: Robot, pose: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Pinocchio configuration of the full model: base pose, leg joints ``q`` (J,), every
    other joint at the robot file's [fixed] angle."""
    qq = pin.neutral(model)
    qq[:7] = pose
    for name, angle in robot.fixed_q_rad.items():
        qq[model.idx_qs[model.getJointId(name)]] = angle
    for j, name in enumerate(robot.joint_names):
        qq[model.idx_qs[model.getJointId(name)]] = q[j]
    return qq


def pinocchio_kinematics(robot: Robot, urdf: Path, pose: np.ndarray, q: np.ndarray
                         ) -> dict[str, np.ndarray]:
    """Contact points (N, L, 3), contact Jacobians (N, L, 3, n), gravity torques (N, L, n) and
    CoM (N, 3), one sample at a time, from the full model."""
    model = full_model(urdf)
    data = model.createData()
    n = robot.joints_per_leg
    cols = np.array([model.idx_vs[model.getJointId(j)] for j in robot.joint_names])
    fids = [model.getFrameId(f) for f in robot.foot_frames]
    offset = np.array([0.0, 0.0, -robot.foot_radius_m])
    out: dict[str, list[Any]] = {"contact": [], "jac": [], "grav": [], "com": []}
    for i in range(len(q)):
        qq = full_q(model, robot, pose[i], q[i])
        pin.computeJointJacobians(model, data, qq)
        pin.framesForwardKinematics(model, data, qq)
        grav = pin.computeGeneralizedGravity(model, data, qq)
        out["com"].append(pin.centerOfMass(model, data, qq).copy())
        out["grav"].append(grav[cols].reshape(robot.n_legs, n))
        out["contact"].append([data.oMf[f].translation + offset for f in fids])
        jacs = []
        for leg, fid in enumerate(fids):
            jac6 = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            c = cols[leg * n:(leg + 1) * n]
            jacs.append(jac6[:3, c] - pin.skew(offset) @ jac6[3:, c])
        out["jac"].append(jacs)
    return {k: np.array(v) for k, v in out.items()}


def random_samples(robot: Robot, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """n base poses (unit quaternions) and joint angles uniform within the limits."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.q_min_rad, robot.q_max_rad, (n, robot.n_joints))
    quat = rng.normal(size=(n, 4))
    pose = np.concatenate([rng.uniform(-2, 2, (n, 3)),
                           quat / np.linalg.norm(quat, axis=1, keepdims=True)], axis=1)
    return pose, q


@pytest.mark.parametrize("name", list(PUBLIC))
def test_loads_with_its_legs_and_full_mass(name: str, loaded: dict[str, Any]) -> None:
    if name not in loaded:
        pytest.skip(f"{PUBLIC[name]} is not installed")
    robot, urdf = loaded[name]
    cfg = tomllib.loads((ROBOTS / f"{name}.toml").read_text())
    assert robot.n_legs == 4 and robot.joints_per_leg == 3 and robot.n_joints == 12
    assert robot.leg_names == ("LF", "RF", "LH", "RH")
    assert robot.joint_names == tuple(j for leg in cfg["legs"] for j in leg["joints"])
    assert robot.total_mass_kg == pytest.approx(pin.computeTotalMass(full_model(urdf)),
                                                rel=1e-12)
    stand = np.array([cfg["stand"].get(j, 0.0) for j in robot.joint_names])
    np.testing.assert_array_equal(robot.stand_q_rad, stand)
    assert np.all(robot.stand_q_rad >= robot.q_min_rad)
    assert np.all(robot.stand_q_rad <= robot.q_max_rad)
    assert np.all(robot.tau_max_nm > 0)


def test_what_the_urdfs_carry_is_read_past(loaded: dict[str, Any]) -> None:
    """The cases are real: mesh ``package://`` URLs, cameras, many fixed joints."""
    texts = {name: urdf.read_text() for name, (_, urdf) in loaded.items()}
    assert sum("package://" in t for t in texts.values()) >= 5
    if "anymal_c" in texts:
        assert texts["anymal_c"].count('type="fixed"') > 20
        assert "camera" in texts["anymal_c"]


@pytest.mark.parametrize("name", list(PUBLIC))
def test_kinematics_match_pinocchio(name: str, loaded: dict[str, Any]) -> None:
    if name not in loaded:
        pytest.skip(f"{PUBLIC[name]} is not installed")
    robot, urdf = loaded[name]
    pose, q = random_samples(robot, 40, seed=7)
    ref = pinocchio_kinematics(robot, urdf, pose, q)
    kin = leg_kinematics(robot, pose, q, chunk=16)
    assert np.abs(kin.contact_world_m - ref["contact"]).max() < TOL
    assert np.abs(kin.jacobian - ref["jac"]).max() < TOL
    scale = max(1.0, float(np.abs(ref["grav"]).max()))
    assert np.abs(kin.gravity_torque_nm - ref["grav"]).max() < TOL * scale
    assert np.abs(kin.com_world_m - ref["com"]).max() < TOL


def test_locked_arm_counts_and_moves_the_com(loaded: dict[str, Any],
                                             tmp_path: Path) -> None:
    """ANYmal B with its Kinova arm: the arm's joints are on no leg, held at [fixed]; its
    mass is in the robot's, and its [fixed] angles move the CoM as Pinocchio says."""
    if "anymal_b_kinova" not in loaded or "anymal_b" not in loaded:
        pytest.skip("anymal-kinova.urdf is not installed")
    robot, urdf = loaded["anymal_b_kinova"]
    arm = [f"j2s6s200_joint_{k}" for k in range(1, 7)]
    assert set(robot.fixed_q_rad) == set(arm) and not set(arm) & set(robot.joint_names)
    arm_kg = pin.computeTotalMass(full_model(urdf)) - pin.computeTotalMass(
        full_model(loaded["anymal_b"][1]))
    assert arm_kg > 1.0
    assert robot.total_mass_kg == pytest.approx(loaded["anymal_b"][0].total_mass_kg + arm_kg,
                                                rel=1e-12)
    text = (ROBOTS / "anymal_b_kinova.toml").read_text()
    stretched = re.sub(r"^j2s6s200_joint_2 = .*$", "j2s6s200_joint_2 = 1.2", text, flags=re.M)
    other = load_robot_file(robot_file(tmp_path, "anymal_b_kinova", urdf, stretched))
    assert other.fixed_q_rad["j2s6s200_joint_2"] == 1.2
    pose, q = random_samples(robot, 5, seed=8)
    com = leg_kinematics(robot, pose, q).com_world_m
    com_other = leg_kinematics(other, pose, q).com_world_m
    np.testing.assert_allclose(com, pinocchio_kinematics(robot, urdf, pose, q)["com"],
                               atol=TOL, rtol=0)
    np.testing.assert_allclose(com_other, pinocchio_kinematics(other, urdf, pose, q)["com"],
                               atol=TOL, rtol=0)
    assert np.linalg.norm(com - com_other, axis=1).min() > 1e-3


def test_zero_effort_limits_are_refused(tmp_path: Path) -> None:
    """Every public URDF above gives its leg joints positive effort limits; with Go1's
    calf limits zeroed (a copy in a temporary directory) the robot file is refused in one line
    naming the file and the joints."""
    urdf = public_urdf("go1")
    text = urdf.read_text()
    assert text.count('effort="35.55"') == 4
    copy = tmp_path / "go1_no_effort.urdf"
    copy.write_text(text.replace('effort="35.55"', 'effort="0"'))
    path = robot_file(tmp_path, "go1", copy)
    with pytest.raises(RobotModelError) as err:
        load_robot_file(path)
    message = str(err.value)
    assert "\n" not in message
    assert copy.name in message or path.name in message
    assert "FL_calf_joint" in message and "effort" in message


def test_leg_instances_of_mirrored_legs(loaded: dict[str, Any]) -> None:
    """ANYmal C's right and hind legs turn about -x: leg instances (a leg several times, in
    any order) give what the whole robot gives for those legs."""
    if "anymal_c" not in loaded:
        pytest.skip("ANYmal C is not installed")
    robot = loaded["anymal_c"][0]
    pose, q = random_samples(robot, 30, seed=9)
    whole = leg_kinematics(robot, pose, q)
    legs = np.array([3, 1, 3, 2])
    n = robot.joints_per_leg
    q_inst = np.concatenate([q[:, leg * n:(leg + 1) * n] for leg in legs], axis=1)
    part = chunk_kernel(robot, pose, q_inst, True, True, False, leg_index=legs)
    np.testing.assert_allclose(part["contact"], whole.contact_world_m[:, legs], atol=1e-12)
    np.testing.assert_allclose(part["jac"], whole.jacobian[:, legs], atol=1e-12)
    np.testing.assert_allclose(part["grav"], whole.gravity_torque_nm[:, legs], atol=1e-12)
