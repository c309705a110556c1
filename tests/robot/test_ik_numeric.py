"""The numerical leg IK against Pinocchio's forward kinematics, on URDFs nobody on the team
wrote (example-robot-data) and on synthetic 2- and 7-joint legs; the dispatch to ATHLETE's
closed form; unreachable targets."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from pipeline.errors import UnreachableError
from pipeline.robot.ik import has_closed_form, leg_ik, solve_ik
from pipeline.robot.ik_numeric import REACH_TOL_M, foot_and_jacobian, solve_dls
from pipeline.robot.model import Robot
from pipeline.robot.rotations import check_base_pose, pose_from_rpy
from tests._support import pinocchio_q
from tests.robot._foreign import PUBLIC_3_JOINT, angles_within, load_public, synthetic_urdf

POS_TOL_M = 1e-6


def pinocchio_contacts(robot: Robot, pose: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(N, L, 3) contact points from Pinocchio's framesForwardKinematics, one sample at a
    time: the foot frame minus the foot radius along world z."""
    model = robot.model
    data = model.createData()
    fids = [model.getFrameId(f) for f in robot.foot_frames]
    out = np.empty((len(q), robot.n_legs, 3))
    for i in range(len(q)):
        pin.framesForwardKinematics(model, data, pinocchio_q(robot, pose[i], q[i]))
        out[i] = [data.oMf[f].translation for f in fids]
    out[..., 2] -= robot.wheel_radius_m
    return out


def random_poses(n: int, seed: int) -> np.ndarray:
    """(n, 7) base poses: within 1 m of the origin, tilted up to 0.3 rad."""
    rng = np.random.default_rng(seed)
    return pose_from_rpy(rng.uniform(-1, 1, (n, 3)), rng.uniform(-0.3, 0.3, (n, 3)))


def round_trip(robot: Robot, n: int, seed: int, q_ref: np.ndarray) -> None:
    """Targets from random angles within limits (Pinocchio FK), solved back by solve_ik from
    ``q_ref``; the solution's Pinocchio contacts must meet them, within the limits."""
    pose = random_poses(n, seed)
    q_true = angles_within(robot, n, seed + 1)
    targets = pinocchio_contacts(robot, pose, q_true)
    q = solve_ik(robot, pose, targets, q_ref)
    assert np.all(q >= robot.q_min_rad) and np.all(q <= robot.q_max_rad)
    err = np.linalg.norm(pinocchio_contacts(robot, pose, q) - targets, axis=2)
    assert err.max() < POS_TOL_M


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("robots")


@pytest.mark.parametrize("name", PUBLIC_3_JOINT)
def test_public_quadrupeds_round_trip_through_pinocchio(name: str, folder: Path) -> None:
    robot = load_public(name, folder)
    assert robot.joints_per_leg == 3 and not has_closed_form(robot)
    # a cold start (all zeros, a stretched or folded leg) for random targets anywhere
    round_trip(robot, 60, seed=3, q_ref=np.zeros(robot.n_joints))


@pytest.mark.parametrize("n_joints", [2, 4, 7])
def test_synthetic_legs_round_trip_through_pinocchio(n_joints: int, folder: Path) -> None:
    robot = synthetic_urdf(n_joints, folder, foot_radius_m=0.03)
    assert robot.joints_per_leg == n_joints
    q_ref = angles_within(robot, 1, seed=9)[0]
    round_trip(robot, 40, seed=11, q_ref=q_ref)


def test_quadruped_warm_start_is_exact(quadruped: Robot) -> None:
    """A reference that solves the targets comes back unchanged (the branch nearest it)."""
    pose = random_poses(40, 5)
    q_true = angles_within(quadruped, 40, 6)
    targets = pinocchio_contacts(quadruped, pose, q_true)
    q = solve_ik(quadruped, pose, targets, q_true)
    np.testing.assert_allclose(q, q_true, atol=1e-9)


def test_redundant_leg_reaches_nearest_reference(folder: Path) -> None:
    """7 joints: the solution is the joint vector nearest q_ref reaching the target (KKT:
    q - q_ref lies in the row space of the foot Jacobian, its null-space part vanishes)."""
    robot = synthetic_urdf(7, folder)
    n = 80
    pose = random_poses(n, 21)
    q_true = angles_within(robot, n, 22) * 0.5
    targets = pinocchio_contacts(robot, pose, q_true)
    rng = np.random.default_rng(23)
    q_ref = q_true + rng.uniform(-0.2, 0.2, q_true.shape)
    q = solve_ik(robot, pose, targets, q_ref)
    n_leg = robot.joints_per_leg
    _, jac = foot_and_jacobian(robot, check_base_pose(pose), q.reshape(n, 4, n_leg),
                               np.arange(4))
    d = (q - q_ref).reshape(n, 4, n_leg)
    pinv = np.linalg.pinv(jac)
    null_part = d - np.einsum("mkij,mkj->mki", pinv @ jac, d)
    assert np.abs(null_part).max() < 1e-8
    # nearer the reference than the angles that generated the targets
    assert np.all(np.linalg.norm(d, axis=2) <= np.linalg.norm(
        (q_true - q_ref).reshape(n, 4, n_leg), axis=2) + 1e-12)


def test_two_joint_leg_least_squares_residual_is_the_distance_to_its_plane(folder: Path) -> None:
    """A planar 2-joint leg reaches only its vertical plane: a target moved off the plane by
    dy is met in the plane (best effort) with residual |dy|, and solve_ik refuses it."""
    robot = synthetic_urdf(2, folder)
    pose = np.array([0.0, 0.0, 0.0, 0, 0, 0, 1.0])
    q_true = np.array([[0.4, 1.2] * 4])
    targets = pinocchio_contacts(robot, pose[None], q_true)[0]
    dy = np.array([0.03, -0.02, 0.01, 0.05])
    off = targets.copy()
    off[:, 1] += dy
    out = solve_dls(robot, pose, off[None], np.arange(4), q_true.reshape(1, 4, 2) + 0.1)
    np.testing.assert_allclose(out.residual_m[0], np.abs(dy), atol=1e-9)
    np.testing.assert_allclose(out.q[0], q_true.reshape(4, 2), atol=1e-7)
    with pytest.raises(UnreachableError, match=r"leg 1 \(leg1\).*sample 0.*reaches only a surface"):
        solve_ik(robot, pose, off[None], q_true[0])


def test_unreachable_target_names_leg_and_sample(quadruped: Robot) -> None:
    pose = np.tile([0.0, 0.0, 0.45, 0, 0, 0, 1.0], (5, 1))
    q0 = np.tile([0.0, 0.6, -1.2], 4)
    feet = pinocchio_contacts(quadruped, pose, np.tile(q0, (5, 1)))
    feet[3, 2, 2] = -0.8  # leg 3 of sample 3: 1.2 m below the hip of a 0.6 m leg
    with pytest.raises(UnreachableError, match=r"leg 3 \(rh\).*sample 3\).*unreachable"):
        solve_ik(quadruped, pose, feet, q0)
    with pytest.raises(UnreachableError, match=r"leg 2: .*NaN"):
        leg_ik(quadruped, 2, pose[0], np.array([np.nan, 0.0, 0.0]), q0[:3])
    out = solve_dls(quadruped, pose, feet, np.arange(4), q0.reshape(4, 3))
    assert out.residual_m[3, 2] > 0.5 and np.delete(out.residual_m.ravel(), 14).max() < REACH_TOL_M


def test_leg_ik_of_one_leg_matches_solve_ik(quadruped: Robot) -> None:
    pose = random_poses(30, 31)
    q_true = angles_within(quadruped, 30, 32)
    targets = pinocchio_contacts(quadruped, pose, q_true)
    q_all = solve_ik(quadruped, pose, targets, q_true * 0.8)
    q_leg = leg_ik(quadruped, 2, pose, targets[:, 1], (q_true * 0.8)[:, 3:6])
    np.testing.assert_allclose(q_leg, q_all[:, 3:6], atol=1e-9)
    only = solve_ik(quadruped, pose, targets, q_true * 0.8, legs=(2,))
    np.testing.assert_array_equal(only[:, :3], (q_true * 0.8)[:, :3])


def test_athlete_keeps_its_closed_form(athlete: Robot) -> None:
    assert has_closed_form(athlete)


def test_limits_steer_to_the_branch_within_them(quadruped: Robot) -> None:
    """Knee limits -2.6..-0.1 rad: from a reference on the mirrored knee branch (+1.2 rad,
    outside them) the IK still ends on the branch within the limits that meets the target."""
    pose = np.array([0.0, 0.0, 0.45, 0, 0, 0, 1.0])
    q_true = np.tile([0.1, 0.5, -1.2], 4)
    targets = pinocchio_contacts(quadruped, pose[None], q_true[None])
    q_mirror = np.tile([0.1, -0.7, 1.2], 4)
    q = solve_ik(quadruped, pose, targets, q_mirror)
    assert np.all(q >= quadruped.q_min_rad) and np.all(q <= quadruped.q_max_rad)
    np.testing.assert_allclose(pinocchio_contacts(quadruped, pose[None], q), targets, atol=1e-9)
    np.testing.assert_allclose(q[0], q_true, atol=1e-7)  # the only solution within limits
    unconstrained = solve_dls(quadruped, pose, targets, np.arange(4), q_mirror.reshape(4, 3),
                              limits=False)
    assert np.all(unconstrained.q[0, :, 2] > 0)  # without limits: the mirrored knee
