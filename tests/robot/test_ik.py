"""Leg inverse kinematics: round trips through the forward kinematics, branches, errors."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.errors import RobotModelError, UnreachableError
from pipeline.robot.ik import leg_geometry, leg_ik, solve_ik, solve_ik_reachable
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.robot.poses import driving_pose, symmetric_footprint
from pipeline.robot.rotations import pose_from_rpy


def _perturbed_targets(robot: Robot, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    pose = pose_from_rpy(rng.uniform([-0.15, -0.15, 1.85], [0.15, 0.15, 2.02], (n, 3)),
                         rng.uniform(-0.08, 0.08, (n, 3)))
    feet = symmetric_footprint(robot)[None] + rng.uniform(-0.1, 0.1, (n, robot.n_legs, 3))
    feet[..., 2] = rng.uniform(0.0, 0.15, (n, robot.n_legs))
    return pose, feet


def test_ik_round_trip_and_policy(athlete: Robot) -> None:
    pose, feet = _perturbed_targets(athlete, 300, seed=5)
    _, q0 = driving_pose(athlete)
    q = solve_ik(athlete, pose, feet, q0)
    kin = leg_kinematics(athlete, pose, q, frames=True)
    np.testing.assert_allclose(kin.contact_world_m, feet, atol=1e-9)
    assert np.all(q >= athlete.q_min_rad - 1e-12) and np.all(q <= athlete.q_max_rad + 1e-12)
    # foot-link policy: the ankle (AP/AR origin) sits straight above the wheel centre
    ankle = kin.joint_origin_world_m[:, :, 4]
    link = kin.foot_world_m - ankle
    np.testing.assert_allclose(link[..., :2], 0.0, atol=1e-9)
    np.testing.assert_allclose(link[..., 2], -0.506, atol=1e-9)
    # ankle roll is kept at its reference
    np.testing.assert_array_equal(q[:, 5::6], np.broadcast_to(q0[5::6], (len(q), 6)))


def test_ik_returns_reference_branch_when_reference_is_a_solution(athlete: Robot) -> None:
    pose, feet = _perturbed_targets(athlete, 50, seed=6)
    _, q0 = driving_pose(athlete)
    q = solve_ik(athlete, pose, feet, q0)
    again = solve_ik(athlete, pose, feet, q)
    np.testing.assert_allclose(again, q, atol=1e-9)


def test_ik_picks_other_knee_branch_near_its_reference(athlete: Robot) -> None:
    base = np.array([0.0, 0.0, 2.0, 0, 0, 0, 1.0])
    target = symmetric_footprint(athlete, 2.0)[0]
    knee_a = leg_ik(athlete, 1, base, target, np.array([0, 0.7, 0.9, 0, 0, 0]))
    knee_b = leg_ik(athlete, 1, base, target, np.array([0, 1.4, -0.9, 0, 1.0, 0]))
    assert knee_a[0, 2] > 0 > knee_b[0, 2]
    for q_leg in (knee_a, knee_b):
        q = np.tile(q_leg[0], 6)
        kin = leg_kinematics(athlete, base, q)
        np.testing.assert_allclose(kin.contact_world_m[0, 0], target, atol=1e-9)


def test_unreachable_target_names_the_leg(athlete: Robot) -> None:
    base = np.array([0.0, 0.0, 2.0, 0, 0, 0, 1.0])
    far = symmetric_footprint(athlete, 3.5)[3]
    with pytest.raises(UnreachableError, match=r"leg 4: .* unreachable: hip-pitch-to-ankle"):
        leg_ik(athlete, 4, base, far)
    with pytest.raises(UnreachableError, match="NaN"):
        leg_ik(athlete, 2, base, np.array([np.nan, 0.0, 0.0]))


def test_driving_pose_is_symmetric_within_limits_at_two_metres(athlete: Robot) -> None:
    base, q = driving_pose(athlete)
    assert base[2] == pytest.approx(2.0)
    per_leg = q.reshape(6, 6)
    np.testing.assert_allclose(per_leg, per_leg[0][None].repeat(6, 0), atol=1e-9)
    assert np.all(q > athlete.q_min_rad) and np.all(q < athlete.q_max_rad)
    kin = leg_kinematics(athlete, base, q)
    np.testing.assert_allclose(kin.contact_world_m[0, :, 2], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.hypot(*kin.contact_world_m[0, :, :2].T), 1.6, atol=1e-12)
    # the documented angles (module docstring of pipeline.robot.poses)
    np.testing.assert_allclose(np.degrees(per_leg[0]), [0, 59.7, 70.9, 0, -40.6, 0], atol=0.05)


def test_closed_form_refuses_other_leg_types(quadruped: Robot) -> None:
    """The closed form's geometry refuses another topology; leg_ik then goes numerical
    (tests/robot/test_ik_numeric.py)."""
    with pytest.raises(RobotModelError, match="not an ATHLETE-type leg"):
        leg_geometry(quadruped, 0)


def test_reachable_mask_matches_sample_by_sample_ik(athlete: Robot) -> None:
    """The batched closed form (every leg and branch of 3000 samples at once, over several
    chunks) says a sample is reached exactly where solve_ik of that sample alone does not
    raise, with the same angles; the reached ones round-trip through the forward kinematics."""
    pose, feet = _perturbed_targets(athlete, 3000, seed=11)
    feet[::7, 2, :2] *= 1.6  # some targets out of reach
    _, q0 = driving_pose(athlete)
    q, ok = solve_ik_reachable(athlete, pose, feet, q0)
    assert 0 < ok.sum() < len(ok)
    for i in range(0, 3000, 37):
        try:
            qi = solve_ik(athlete, pose[i], feet[i:i + 1], q0)
        except UnreachableError:
            assert not ok[i]
            continue
        assert ok[i]
        np.testing.assert_allclose(q[i], qi[0], atol=1e-12)
    kin = leg_kinematics(athlete, pose[ok], q[ok])
    np.testing.assert_allclose(kin.contact_world_m, feet[ok], atol=1e-9)
    with pytest.raises(UnreachableError, match=r"leg 3: .*\(sample 0\)"):
        solve_ik(athlete, pose[::7], feet[::7], q0)
