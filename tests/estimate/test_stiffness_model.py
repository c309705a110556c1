"""The stiffness model of :mod:`pipeline.estimate.stiffness` against the spring-mass solver
(:func:`pipeline.statics.compliant.solve_compliant`, an independent Newton solution of eqs.
2.5-2.14) on any robot the robot file describes: with the true springs and grounds, the tilt
the model needs away from the sagged attitude is zero; with a wrong spring it is not."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import issparse
from scipy.spatial.transform import Rotation

from pipeline.estimate.tilt_model import SPARSE_PARAMS, TiltFit, contact_geometry, tilt_residual
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.statics.compliant import apply_sag, solve_compliant
from pipeline.statics.springs import Springs
from tests._support import central_difference


def _poses(robot: Robot, n: int, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """Body shifted about its stand over n samples; (sagged pose (n, 7), wheel centres and
    CoM in {R}, pre-sag up in {R}, lift (n, L))."""
    q = np.tile(robot.stand_q_rad, (n, 1))
    ident = np.tile([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], (n, 1))
    body = leg_kinematics(robot, ident, q, jacobians=False, gravity=False)
    centres, com = body.foot_world_m, body.com_world_m
    pose = ident.copy()
    reach = np.linalg.norm(centres[0, :, :2], axis=1).mean()
    pose[:, :2] = rng.uniform(-0.05, 0.05, (n, 2)) * reach
    pose[:, 2] = -(centres[0, :, 2].mean() - robot.wheel_radius_m)
    kin = leg_kinematics(robot, pose, q, jacobians=False, gravity=False)
    return pose, kin.contact_world_m, kin.com_world_m, centres, com


@pytest.mark.parametrize("name", ["athlete", "quadruped"])
def test_model_tilt_vanishes_on_the_spring_mass_truth(name: str,
                                                      request: pytest.FixtureRequest) -> None:
    robot: Robot = request.getfixturevalue(name)
    rng = np.random.default_rng(3)
    pose, contact, com_w, centres, com_b = _poses(robot, 40, rng)
    k0 = float(robot.default_k_zz_n_m or 4e4)
    k = k0 * rng.uniform(0.6, 1.2, robot.n_legs)
    springs = Springs.create(robot.n_legs, k0, k0, k)
    sol = solve_compliant(contact, com_w, robot.weight_n, springs)
    sagged = apply_sag(pose, com_w, sol.sag_translation_m, sol.sag_rotvec_rad)
    up = Rotation.from_quat(pose[:, 3:]).inv().apply([0.0, 0.0, 1.0])
    x, y, vz = contact_geometry(sagged[:, 3:], centres - robot.wheel_radius_m * up[:, None, :],
                         com_b)
    idx = np.tile(np.arange(robot.n_legs), (len(pose), 1))
    tilt = np.abs(sol.sag_rotvec_rad[:, :2]).max()
    assert tilt > 1e-4  # the sag is there to see
    res = tilt_residual(k, np.zeros(robot.n_legs), idx, x, y, vz, robot.weight_n)
    assert np.abs(res).max() < 2e-3 * tilt
    wrong = k.copy()
    wrong[0] *= 0.6
    res_w = tilt_residual(wrong, np.zeros(robot.n_legs), idx, x, y, vz, robot.weight_n)
    assert np.abs(res_w).max() > 0.05 * tilt


@pytest.mark.parametrize("n_bins", [40, 150])  # a dense and a sparse Jacobian
def test_fit_jacobian_is_the_derivative_of_its_residuals(athlete: Robot, n_bins: int) -> None:
    """:meth:`TiltFit.jacobian` in closed form against central differences of
    :meth:`TiltFit.residuals`, at a point away from the start (springs, grounds and the
    mounting error all off their references), with feet in the air and footfalls that
    change between bins."""
    robot = athlete
    rng = np.random.default_rng(11)
    _, _, _, centres, com_b = _poses(robot, n_bins, rng)
    n_l = robot.n_legs
    idx = np.tile(np.arange(n_l), (n_bins, 1)) + n_l * (np.arange(n_bins) // 5)[:, None]
    idx[np.arange(n_bins), rng.integers(0, n_l, n_bins)] = -1  # one foot in the air
    n_p = int(idx.max()) + 1
    rot = Rotation.from_rotvec(rng.normal(0.0, 0.02, (n_bins, 3))).as_matrix()
    k0 = float(robot.default_k_zz_n_m or 4e4)
    fit = TiltFit(rot, centres - robot.wheel_radius_m, com_b, idx,
                  k0 * rng.uniform(0.7, 1.3, n_p), rng.uniform(1e-4, 3e-4, n_bins),
                  robot.weight_n, 0.0)
    theta = np.concatenate([rng.normal(0.0, 0.3, n_p), rng.normal(0.0, 0.01, n_p),
                            [0.004, -0.006]])
    jac = fit.jacobian(theta)
    assert issparse(jac) == (fit.n_params > SPARSE_PARAMS)
    dense = jac.toarray() if issparse(jac) else jac
    fd = central_difference(fit.residuals, theta, h=1e-7)
    assert dense.shape == fd.shape
    assert np.abs(dense - fd).max() < 1e-5 * np.abs(fd).max()
    assert np.abs(fd[:, -2:]).max() > 1.0  # the mounting columns are not trivially zero
