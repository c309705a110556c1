"""Chapter-5 tolerances: hand-checked roots and an independent re-evaluation at the limits."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.gait.reference import plan_reference_gait
from pipeline.gait.sensitivity import (
    _max_ratio_tilted,
    sensitivity,
    tolerable_normal,
    tolerable_tangential,
    tolerances,
)
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.robot.poses import hip_azimuths_rad
from pipeline.statics.pseudoinverse import zero_interaction_forces


def test_roots_by_hand() -> None:
    # one leg, one joint loaded (others zero slope): tau = 50, J_z = 0.5, tau_max = 100
    tau = np.array([[50.0, 0.0]])
    jac = np.zeros((1, 3, 2))
    jac[0, 2, 0] = 0.5
    jac[0, 0, 0] = -0.25
    tmax = np.array([[100.0, 100.0]])
    # 50 - 0.5 d = -100 -> d = 300 N
    assert tolerable_normal(tau, jac, tmax)[0] == pytest.approx(300.0)
    # tangential along +x: 50 + 0.25 d = +-100 -> d = 200 or -600 -> |200|
    assert tolerable_tangential(tau, jac, tmax, np.array([[1.0, 0, 0]]))[0] == pytest.approx(200)
    # already saturated joint -> negative tolerance
    assert tolerable_normal(np.array([[120.0, 0.0]]), jac, tmax)[0] < 0
    assert np.allclose(sensitivity(jac, tmax)[0, 0], [0.0025, 0.0, 0.005])


@pytest.fixture(scope="module")
def lift_pose(athlete: Robot) -> dict:
    plan = plan_reference_gait(athlete, distance_m=1.5)
    w = next(m for m in plan.moves if m.step == 3 and m.kind == "lift").goal
    kin = leg_kinematics(athlete, w.base_pose, w.q_rad[None])
    ld = w.lift_m <= 0
    f = zero_interaction_forces(kin.contact_world_m, kin.com_world_m, athlete.weight_n,
                                ld[None])[0][ld]
    jac = kin.jacobian[0][ld]
    tau = kin.gravity_torque_nm[0][ld] - np.einsum("cij,ci->cj", jac, f)
    return {"tau": tau, "f": f, "jac": jac, "tm": athlete.tau_max_nm.reshape(6, 6)[ld],
            "az": hip_azimuths_rad(athlete)[ld], "tg": kin.gravity_torque_nm[0][ld]}


def test_tolerances_saturate_exactly_at_the_limit(lift_pose: dict) -> None:
    p = lift_pose
    k = np.full(len(p["f"]), 39227.0)
    t = tolerances(p["tau"], p["f"], p["jac"], p["tm"], p["az"], k, k)
    for i in range(len(p["f"])):
        def ratio(delta: np.ndarray, i: int = i) -> float:
            tau = p["tg"][i] - p["jac"][i].T @ (p["f"][i] + delta)
            return float(np.max(np.abs(tau) / p["tm"][i]))
        dz = t.delta_fz_n[i]
        assert ratio(np.array([0, 0, dz])) == pytest.approx(1.0, abs=1e-9)
        assert ratio(np.array([0, 0, 0.99 * dz])) < 1.0
        radial = np.array([np.cos(p["az"][i]), np.sin(p["az"][i]), 0.0])
        dx = t.delta_fx_n[i]
        hit = [ratio(s * dx * radial) for s in (1.0, -1.0)]
        assert max(hit) == pytest.approx(1.0, abs=1e-9)
        assert ratio(0.99 * dx * radial) < 1.0 and ratio(-0.99 * dx * radial) < 1.0
        assert t.bump_m[i] == pytest.approx(dz / 39227.0)
        alpha = t.slope_rad[i]
        if np.isfinite(alpha):
            dirs = [radial, -radial, np.array([-radial[1], radial[0], 0]),
                    np.array([radial[1], -radial[0], 0])]
            at = [_max_ratio_tilted(p["tau"][i:i + 1], p["jac"][i:i + 1], p["tm"][i:i + 1],
                                    p["f"][i:i + 1], d[None], np.array([alpha, 0.98 * alpha]))
                  for d in dirs]
            assert max(a[0, 0] for a in at) == pytest.approx(1.0, abs=5e-3)
            assert max(a[0, 1] for a in at) < 1.0
