"""The standing pose of any robot from its robot file's [stand] angles (Pinocchio's forward
kinematics as the check), and the standard poses of robots without ATHLETE's legs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.errors import RobotModelError
from pipeline.robot.model import Robot, load_robot_file
from pipeline.robot.poses import (
    STAND_PLANE_TOL_M,
    driving_pose,
    hip_azimuths_rad,
    stand_pose,
    symmetric_footprint,
)
from pipeline.robot.quadruped import quadruped_robot_file, stand_height_m
from tests.robot._foreign import PUBLIC_3_JOINT, load_public
from tests.robot.test_ik_numeric import pinocchio_contacts


@pytest.fixture(scope="module")
def quad() -> Robot:
    return load_robot_file(quadruped_robot_file())


def _check_standing(robot: Robot, base: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The Pinocchio contact points (L, 3) of a stand pose: level chassis, lowest foot at 0."""
    np.testing.assert_array_equal(base[3:], [0.0, 0.0, 0.0, 1.0])
    feet = pinocchio_contacts(robot, base[None], q[None])[0]
    assert feet[:, 2].min() == pytest.approx(0.0, abs=1e-12)
    assert feet[:, 2].max() <= STAND_PLANE_TOL_M
    return feet


def test_shipped_quadruped_stands_at_its_documented_height(quad: Robot) -> None:
    base, q = stand_pose(quad)
    np.testing.assert_array_equal(q, quad.stand_q_rad)
    _check_standing(quad, base, q)
    assert base[2] == pytest.approx(stand_height_m(), abs=1e-9)


@pytest.mark.parametrize("name", PUBLIC_3_JOINT)
def test_public_quadrupeds_stand_on_one_plane(name: str, tmp_path: Path) -> None:
    robot = load_public(name, tmp_path)
    base, q = stand_pose(robot)
    feet = _check_standing(robot, base, q)
    # the feet surround the chassis centre: one per quadrant, as the hips
    quadrant = np.sign(feet[:, :2])
    np.testing.assert_array_equal(quadrant, np.sign(robot.placement_pos_m[:, 0, :2]))


def test_stand_off_one_plane_names_the_legs(quad: Robot) -> None:
    q = quad.stand_q_rad.copy()
    q[4] += 0.3  # RF's hip flexion: its foot swings up off the plane of the others
    with pytest.raises(RobotModelError, match=r"one horizontal plane.*RF \d+\.\d mm") as err:
        stand_pose(quad, q)
    assert "LF" not in str(err.value) and "LH" not in str(err.value)


def test_standard_poses_of_a_quadruped_are_its_stand(quad: Robot) -> None:
    base, q = stand_pose(quad)
    d_base, d_q = driving_pose(quad)
    np.testing.assert_array_equal(d_base, base)
    np.testing.assert_array_equal(d_q, q)
    feet = _check_standing(quad, base, q)
    np.testing.assert_allclose(symmetric_footprint(quad), feet * [1, 1, 0], atol=1e-9)
    # moved: a lower chassis and a wider footprint, solved by the IK within the limits
    low_base, low_q = driving_pose(quad, height_m=base[2] - 0.05,
                                   foot_radius_m=float(np.hypot(*feet[0, :2])) + 0.02)
    assert low_base[2] == pytest.approx(base[2] - 0.05)
    wide = symmetric_footprint(quad, float(np.hypot(*feet[0, :2])) + 0.02)
    np.testing.assert_allclose(pinocchio_contacts(quad, low_base[None], low_q[None])[0], wide,
                               atol=1e-6)
    assert np.all(low_q >= quad.q_min_rad) and np.all(low_q <= quad.q_max_rad)
    np.testing.assert_allclose(np.arctan2(wide[:, 1], wide[:, 0]),
                               np.arctan2(feet[:, 1], feet[:, 0]), atol=1e-12)


def test_hip_azimuths_of_a_quadruped(quad: Robot) -> None:
    az = np.degrees(hip_azimuths_rad(quad))  # legs LF RF LH RH
    assert 0 < az[0] < 90 and -90 < az[1] < 0 and 90 < az[2] < 180 and -180 < az[3] < -90
