"""Null-space LPs, tolerances and payload capacity on the quadruped's crawl (thesis ch. 5-6):
equilibrium and friction of the LP forces, the LP never worse than zero interaction, three-foot
moves whose vertical forces statics fixes, a tolerance that saturates its joint exactly, and a
capacity at which the re-planned gait peaks at 100 %."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.gait.payload import payload_capacity
from pipeline.gait.predict import Prediction, Scenario, predict
from pipeline.robot.model import Robot, load_robot_file
from pipeline.robot.quadruped import quadruped_robot_file

SCENARIO = Scenario(distance_m=0.6, payload_kg=0.0, mu_s=0.6, workers=1,
                    approaches=("reference", "tangential_lp", "full_lp"))


@pytest.fixture(scope="module")
def quad() -> Robot:
    return load_robot_file(quadruped_robot_file())


@pytest.fixture(scope="module")
def pred(quad: Robot) -> Prediction:
    return predict(quad, SCENARIO)


def test_lp_forces_balance_and_beat_zero_interaction(quad: Robot, pred: Prediction) -> None:
    ref = pred.approaches["reference"].cost.moves
    for name in ("tangential_lp", "full_lp"):
        moves = pred.approaches[name].cost.moves
        assert not any(m.infeasible for m in moves)
        for m, r in zip(moves, ref, strict=True):
            f = m.forces_world_n
            assert np.allclose(f.sum(axis=0), [0, 0, quad.weight_n], atol=1e-5 * quad.weight_n)
            tang = np.hypot(f[m.loaded, 0], f[m.loaded, 1])
            assert np.all(tang <= SCENARIO.mu_s * f[m.loaded, 2] + 1e-6)
            assert m.max_ratio <= r.max_ratio + 1e-7
            if m.loaded.sum() == 3:  # on three feet statics fixes the vertical forces
                assert np.allclose(f[:, 2], r.forces_world_n[:, 2], atol=1e-4)
        assert pred.approaches[name].peak < pred.approaches["reference"].peak


def test_tolerance_saturates_its_joint(quad: Robot, pred: Prediction) -> None:
    """Eqs. 5.5-5.13: raising the normal force of a loaded foot by delta f_z* brings one of
    its joints exactly to tau_max; the bump is delta f_z* / k_z with the robot's k_zz."""
    from pipeline.robot.kinematics import leg_kinematics

    m = pred.approaches["reference"].cost.peak_move
    assert m is not None and m.tolerances is not None
    tol = m.tolerances
    assert np.allclose(tol.bump_m, tol.delta_fz_n / quad.default_k_zz_n_m)
    wp = next(w for w in pred.approaches["reference"].plan.moves if w.index == m.index).goal
    kin = leg_kinematics(quad, wp.base_pose[None], wp.q_rad[None])
    legs = np.flatnonzero(m.loaded)
    tau_max = quad.tau_max_nm.reshape(4, 3)
    for c, leg in enumerate(legs):
        jac = kin.jacobian[0, leg]
        f = m.forces_world_n[leg].copy()
        tau0 = kin.gravity_torque_nm[0, leg] - jac.T @ f
        assert np.allclose(np.abs(tau0) / tau_max[leg], m.tau_ratio.reshape(4, 3)[leg])
        f[2] += tol.delta_fz_n[c]
        tau = kin.gravity_torque_nm[0, leg] - jac.T @ f
        assert float((np.abs(tau) / tau_max[leg]).max()) == pytest.approx(1.0, abs=1e-9)


def test_payload_capacity_is_where_the_replanned_gait_saturates(quad: Robot) -> None:
    sc = Scenario(distance_m=0.4, payload_kg=0.0, workers=1, approaches=("reference",),
                  with_tolerances=False)
    cap = payload_capacity(quad, sc, "reference")
    assert cap.converged and 0.0 < cap.payload_kg < quad.total_mass_kg
    again = predict(quad, Scenario(distance_m=0.4, payload_kg=cap.payload_kg, workers=1,
                                   approaches=("reference",), with_tolerances=False))
    assert again.approaches["reference"].peak == pytest.approx(1.0, abs=1e-3)
