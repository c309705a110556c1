"""The spring-mass model (thesis 2.2.2): equilibrium, Fig. 2.7, limits, transitions, errors."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.errors import InputValueError, SpringsError, StaticsError
from pipeline.robot.ik import solve_ik
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.robot.poses import driving_pose, symmetric_footprint
from pipeline.robot.rotations import pose_from_rpy
from pipeline.statics.compliant import solve_compliant
from pipeline.statics.compliant_lm import solve_compliant_lm
from pipeline.statics.pseudoinverse import zero_interaction_forces
from pipeline.statics.springs import KGF_N, Springs


def walking_samples(robot: Robot, n: int, seed: int) -> tuple[np.ndarray, ...]:
    """Body offsets around the driving pose, feet fixed, one foot per sample partly lifted."""
    rng = np.random.default_rng(seed)
    _, q0 = driving_pose(robot)
    pose = pose_from_rpy(rng.uniform([-0.1, -0.1, 1.95], [0.1, 0.1, 2.02], (n, 3)),
                         rng.uniform(-0.03, 0.03, (n, 3)))
    feet = np.broadcast_to(symmetric_footprint(robot), (n, robot.n_legs, 3)).copy()
    lifted = rng.integers(0, robot.n_legs, n)
    lift = np.zeros((n, robot.n_legs))
    lift[np.arange(n), lifted] = rng.uniform(0.0, 0.08, n)
    feet[..., 2] += lift
    q = solve_ik(robot, pose, feet, q0)
    kin = leg_kinematics(robot, pose, q)
    return kin.contact_world_m, kin.com_world_m, lift


def test_equilibrium_residuals_on_every_sample(athlete: Robot) -> None:
    contact, com, lift = walking_samples(athlete, 2000, seed=11)
    rng = np.random.default_rng(12)
    springs = Springs.create(6, rng.uniform(3, 5, 6) * KGF_N * 1e3,
                             rng.uniform(3, 5, 6) * KGF_N * 1e3, rng.uniform(3, 5, 6) * KGF_N * 1e3)
    w = athlete.weight_n
    res = solve_compliant(contact, com, w, springs, lift)
    assert res.converged.all()
    f = res.forces_world_n
    # independent check: balance about the displaced CoM using the displaced contact points
    com_after = com + res.sag_translation_m
    force_sum = f.sum(axis=1) + np.array([0.0, 0.0, -w])
    moment = np.cross(res.contact_after_m - com_after[:, None], f).sum(axis=1)
    assert np.abs(force_sum).max() < 1e-6 * w
    assert np.abs(moment).max() < 1e-6 * w
    assert (f[..., 2] >= 0).all()
    # forces follow eq. 2.13: f_z = k_zz * compression where in contact, 0 elsewhere
    expected = np.where(res.in_contact, springs.k_zz_n_per_m * res.compression_m, 0.0)
    np.testing.assert_allclose(f[..., 2], expected, rtol=1e-12, atol=1e-9)


def test_matches_per_sample_levenberg_marquardt(athlete: Robot) -> None:
    contact, com, lift = walking_samples(athlete, 12, seed=13)
    springs = Springs.create(6, 3.5e4, 4.5e4, np.linspace(3.0e4, 5.0e4, 6))
    batched = solve_compliant(contact, com, athlete.weight_n, springs, lift)
    lm_forces, lm_sag = solve_compliant_lm(contact, com, athlete.weight_n, springs, lift)
    np.testing.assert_allclose(batched.forces_world_n, lm_forces, atol=1e-6 * athlete.weight_n)
    np.testing.assert_allclose(batched.sag_translation_m, lm_sag[:, :3], atol=1e-9)
    np.testing.assert_allclose(batched.sag_rotvec_rad, lm_sag[:, 3:], atol=1e-9)


def test_figure_2_7_m_robot_halving_middle_stiffness_halves_its_load() -> None:
    contact = np.array([[[-1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]])
    com = np.array([[0.0, 0.0, 0.8]])
    weight = 3000.0
    k = 4e4
    equal = solve_compliant(contact, com, weight, Springs.create(3, k, k, k))
    np.testing.assert_allclose(equal.forces_world_n[0, :, 2], weight / 3, rtol=1e-9)
    soft = solve_compliant(contact, com, weight, Springs.create(3, k, k, [k, k / 2, k]))
    fz = soft.forces_world_n[0, :, 2]
    assert fz[1] / fz[0] == pytest.approx(0.5, rel=1e-9)
    assert fz[1] / fz[2] == pytest.approx(0.5, rel=1e-9)
    np.testing.assert_allclose(fz, weight * np.array([0.4, 0.2, 0.4]), rtol=1e-9)


def test_symmetric_pose_gives_weight_over_six(athlete: Robot) -> None:
    base, q = driving_pose(athlete)
    kin = leg_kinematics(athlete, base, q)
    res = solve_compliant(kin.contact_world_m, kin.com_world_m, athlete.weight_n,
                          Springs.uniform(6))
    np.testing.assert_allclose(res.forces_world_n[0, :, 2], athlete.weight_n / 6, rtol=1e-9)
    np.testing.assert_allclose(res.forces_world_n[0, :, :2], 0.0, atol=1e-6)
    # sag of a level robot on equal springs: straight down by W / (6 k)
    assert res.sag_translation_m[0, 2] == pytest.approx(-athlete.weight_n / (6 * 4 * KGF_N * 1e3))


def test_stiff_equal_isotropic_springs_converge_to_pseudo_inverse(athlete: Robot) -> None:
    contact, com, lift = walking_samples(athlete, 200, seed=14)
    lift = np.where(lift > 0, np.inf, 0.0)  # the lifted foot is in the air
    loaded = np.isfinite(lift)
    pinv = zero_interaction_forces(contact, com, athlete.weight_n, loaded)
    errors = []
    for k in (1e5, 1e7, 1e9):
        res = solve_compliant(contact, com, athlete.weight_n, Springs.create(6, k, k, k), lift)
        errors.append(np.abs(res.forces_world_n - pinv).max())
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-4 * athlete.weight_n


def test_partial_lift_transition(athlete: Robot) -> None:
    base, q = driving_pose(athlete)
    kin = leg_kinematics(athlete, base, q)
    springs = Springs.uniform(6)
    heights = np.linspace(0.0, 0.08, 41)
    lift = np.zeros((len(heights), 6))
    lift[:, 0] = heights
    n = len(heights)
    res = solve_compliant(np.repeat(kin.contact_world_m, n, 0), np.repeat(kin.com_world_m, n, 0),
                          athlete.weight_n, springs, lift)
    f1 = res.forces_world_n[:, 0, 2]
    assert np.all(np.diff(f1) <= 1e-9)  # unloads monotonically as it rises
    partial = (f1 > 1.0) & (f1 < athlete.weight_n / 6 - 1.0)
    assert partial.sum() >= 5  # a real transition, not a switch
    assert f1[-1] == 0.0 and not res.in_contact[-1, 0]
    # once released, the answer equals the foot being in the air
    air = solve_compliant(kin.contact_world_m, kin.com_world_m, athlete.weight_n, springs,
                          np.array([[np.inf, 0, 0, 0, 0, 0]]))
    np.testing.assert_allclose(res.forces_world_n[-1], air.forces_world_n[0], atol=1e-6)


def test_two_stage_tweel_beyond_the_break(athlete: Robot) -> None:
    heavy = athlete.with_payload(2500.0)
    base, q = driving_pose(heavy)
    kin = leg_kinematics(heavy, base, q)
    tweel = Springs.tweel(6)
    res = solve_compliant(kin.contact_world_m, kin.com_world_m, heavy.weight_n, tweel)
    per_foot = heavy.weight_n / 6
    assert per_foot > 500 * KGF_N
    k1, k2, fb = 7.5 * KGF_N * 1e3, 40 * KGF_N * 1e3, 500 * KGF_N
    expected_sag = fb / k1 + (per_foot - fb) / k2
    np.testing.assert_allclose(res.forces_world_n[0, :, 2], per_foot, rtol=1e-9)
    assert -res.sag_translation_m[0, 2] == pytest.approx(expected_sag, rel=1e-9)


def test_pulling_foot_is_released() -> None:
    a = 1.0
    contact = np.array([[[a, a, 0], [-a, a, 0], [-a, -a, 0], [a, -a, 0]]], dtype=float)
    com = np.array([[0.7 * a, 0.7 * a, 0.5]])
    weight = 2000.0
    pinv = zero_interaction_forces(contact, com, weight, np.ones((1, 4), bool))
    assert pinv[0, 2, 2] < 0  # the far corner would have to pull
    k = 1e9
    res = solve_compliant(contact, com, weight, Springs.create(4, k, k, k))
    assert res.forces_world_n[0, 2, 2] == 0.0 and not res.in_contact[0, 2]
    three = zero_interaction_forces(contact, com, weight, np.array([[True, True, False, True]]))
    np.testing.assert_allclose(res.forces_world_n, three, atol=1e-4 * weight)


def test_bad_input_is_refused(athlete: Robot) -> None:
    base, q = driving_pose(athlete)
    kin = leg_kinematics(athlete, base, q)
    c, m, w = kin.contact_world_m, kin.com_world_m, athlete.weight_n
    with pytest.raises(SpringsError, match="k_zz of leg 4"):
        Springs.create(6, 1e4, 1e4, [1e4, 1e4, 1e4, 0.0, 1e4, 1e4])
    with pytest.raises(SpringsError, match="k_xx of leg 1"):
        Springs.create(6, -1.0, 1e4, 1e4)
    with pytest.raises(StaticsError, match="only 2 feet"):
        solve_compliant(c, m, w, Springs.uniform(6), np.array([[np.inf] * 4 + [0, 0]]))
    with pytest.raises(InputValueError, match="NaN"):
        solve_compliant(np.full_like(c, np.nan), m, w, Springs.uniform(6))
    with pytest.raises(InputValueError, match="springs are given for 4"):
        solve_compliant(c, m, w, Springs.uniform(4))
    # centre of mass far outside the support: the robot tips, no equilibrium
    with pytest.raises(StaticsError, match="no statically stable"):
        solve_compliant(c, m + np.array([3.0, 0, 0]), w, Springs.uniform(6))
    flagged = solve_compliant(c, m + np.array([3.0, 0, 0]), w, Springs.uniform(6),
                              on_failure="flag")
    assert not flagged.converged[0] and np.isnan(flagged.forces_world_n[0]).all()


def test_newton_jacobian_matches_finite_differences() -> None:
    """The hand-expanded Jacobian of the balance residual (the Newton kernel's) against
    central differences, with partly lifted feet inside the tangential ramp and rotated
    bodies; and LM's analytic Jacobian (through the SO(3) left Jacobian) likewise."""
    from pipeline.statics.compliant import balance_residual_jacobian as kernel
    from pipeline.statics.compliant import increment_rotations as _increment
    from pipeline.statics.compliant_lm import spring_jacobian, spring_residual

    rng = np.random.default_rng(41)
    n, n_legs = 60, 6
    rho0 = rng.normal(size=(3, n, n_legs))
    rho0[2] = -2.0 + 0.01 * rng.normal(size=(n, n_legs))
    lift = np.abs(rng.normal(scale=0.02, size=(n, n_legs)))
    lift[:, :3] = 0.0
    w = np.full(n, 8780.0)
    springs = Springs.create(6, rng.uniform(3e4, 5e4, 6), rng.uniform(3e4, 5e4, 6),
                             rng.uniform(3e4, 5e4, 6))
    d = rng.normal(scale=0.01, size=(n, 3))
    d[:, 2] = -0.03
    rot = _increment(rng.normal(scale=0.01, size=(n, 3)))
    _, jac = kernel(d, rot, rho0, lift, springs, w)
    h = 1e-7
    fd = np.zeros_like(jac)
    for k in range(6):
        du = np.zeros((n, 6))
        du[:, k] = h
        rp = kernel(d + du[:, :3], _increment(du[:, 3:]) @ rot, rho0, lift, springs, w)[0]
        rm = kernel(d - du[:, :3], _increment(-du[:, 3:]) @ rot, rho0, lift, springs, w)[0]
        fd[:, :, k] = (rp - rm) / (2 * h)
    assert np.abs(jac - fd).max() < 1e-5 * np.abs(jac).max()
    for i in range(5):
        u = np.concatenate([d[i], rng.normal(scale=0.05, size=3)])
        args = (rho0[:, i].T, lift[i], springs, float(w[i]))
        num = np.stack([(spring_residual(u + h * e, *args) - spring_residual(u - h * e, *args))
                        / (2 * h) for e in np.eye(6)], axis=1)
        ana = spring_jacobian(u, *args)
        assert np.abs(ana - num).max() < 1e-5 * np.abs(num).max()
