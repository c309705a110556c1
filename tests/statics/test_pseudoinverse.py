"""Zero-interaction forces: balance, symmetry, minimum norm, refusals."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.errors import StaticsError
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.robot.poses import driving_pose
from pipeline.statics.pseudoinverse import grasp_matrix, zero_interaction_forces


def test_symmetric_pose_each_foot_carries_a_sixth(athlete: Robot) -> None:
    base, q = driving_pose(athlete)
    kin = leg_kinematics(athlete, base, q)
    f = zero_interaction_forces(kin.contact_world_m, kin.com_world_m, athlete.weight_n,
                                np.ones((1, 6), bool))
    np.testing.assert_allclose(f[0, :, 2], 895 * 9.81 / 6, rtol=1e-12)
    np.testing.assert_allclose(f[0, :, :2], 0.0, atol=1e-9)


def test_balance_and_minimum_norm_on_random_supports() -> None:
    rng = np.random.default_rng(21)
    n = 500
    contact = rng.uniform(-2, 2, (n, 6, 3))
    contact[..., 2] = rng.uniform(-0.05, 0.05, (n, 6))
    com = np.concatenate([rng.uniform(-0.3, 0.3, (n, 2)), rng.uniform(1.5, 2.5, (n, 1))], 1)
    loaded = rng.random((n, 6)) < 0.8
    loaded[:, :3] = True
    w = 8780.0
    f = zero_interaction_forces(contact, com, w, loaded)
    assert np.all(f[~loaded] == 0.0)
    gamma = grasp_matrix(contact, com)
    wrench = np.einsum("nij,nj->ni", gamma, f.reshape(n, -1))
    np.testing.assert_allclose(wrench, np.broadcast_to([0, 0, w, 0, 0, 0], (n, 6)),
                               atol=1e-8 * w)
    # minimum norm: adding any null-space vector of the loaded columns increases |f|
    i = 0
    cols = np.repeat(loaded[i], 3)
    g = gamma[i][:, cols]
    _, _, vt = np.linalg.svd(g)
    null = vt[6:]
    base_norm = np.linalg.norm(f[i].reshape(-1)[cols])
    for v in null:
        assert np.linalg.norm(f[i].reshape(-1)[cols] + 10.0 * v) > base_norm


def test_fewer_than_three_feet_and_collinear_feet_are_refused() -> None:
    contact = np.array([[[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0]]])
    com = np.array([[0.0, 0.0, 1.0]])
    with pytest.raises(StaticsError, match=r"sample 0 has 2 loaded feet \(\[1 2\]"):
        zero_interaction_forces(contact, com, 100.0, np.array([[True, True, False, False]]))
    line = np.array([[[1.0, 0, 0], [0.0, 0, 0], [-1.0, 0, 0]]])
    with pytest.raises(StaticsError, match="collinear"):
        zero_interaction_forces(line, com, 100.0, np.ones((1, 3), bool))
