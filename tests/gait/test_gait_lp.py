"""The null-space LP (thesis ch. 6): physics residuals, an independent formulation, the
single-leg V shape, infeasibility."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import null_space
from scipy.optimize import linprog

from pipeline.gait.lp import LPWorkspace, build_lp, force_lp, solve_lp
from pipeline.gait.reference import plan_reference_gait
from pipeline.gait.zistatics import grasp
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot
from pipeline.robot.poses import driving_pose
from pipeline.statics.pseudoinverse import zero_interaction_forces


def _lift_pose(robot: Robot, step: int = 4) -> dict:
    plan = plan_reference_gait(robot, distance_m=1.5)
    mv = next(m for m in plan.moves if m.step == step and m.kind == "lift")
    w = mv.goal
    kin = leg_kinematics(robot, w.base_pose, w.q_rad[None])
    ld = w.lift_m <= 0
    tau_max = robot.tau_max_nm.reshape(6, 6)[ld]
    return {"tg": kin.gravity_torque_nm[0][ld], "jac": kin.jacobian[0][ld], "tm": tau_max,
            "p": kin.contact_world_m[0][ld], "c": kin.com_world_m[0], "w": robot.weight_n,
            "fzi": zero_interaction_forces(kin.contact_world_m, kin.com_world_m,
                                           robot.weight_n, ld[None])[0][ld]}


@pytest.fixture(scope="module")
def pose(athlete: Robot) -> dict:
    return _lift_pose(athlete)


def _zi_ratio(p: dict) -> float:
    tau = p["tg"] - np.einsum("cij,ci->cj", p["jac"], p["fzi"])
    return float(np.abs(tau / p["tm"]).max())


@pytest.mark.parametrize("variant", ["tangential", "full"])
def test_lp_solution_is_physical_and_no_worse_than_zero_interaction(pose: dict, variant: str
                                                                    ) -> None:
    mu_s = 0.8
    sol = force_lp(pose["tg"], pose["jac"], pose["tm"], pose["p"], pose["c"], pose["w"], mu_s,
                   variant, pose["fzi"][:, 2])
    assert sol.status == "optimal"
    f = sol.forces
    wrench = grasp(pose["p"], pose["c"]) @ f.ravel() - np.array([0, 0, pose["w"], 0, 0, 0])
    assert np.abs(wrench).max() < 1e-6
    mu_c = mu_s / np.sqrt(2)
    assert np.all(f[:, 2] >= -1e-9)
    assert np.all(np.abs(f[:, :2]) <= mu_c * f[:, 2][:, None] + 1e-6)
    assert sol.t <= _zi_ratio(pose) + 1e-9
    ratios = np.abs(pose["tg"] - np.einsum("cij,ci->cj", pose["jac"], f)) / pose["tm"]
    assert ratios.max() == pytest.approx(sol.t, abs=1e-9)
    if variant == "tangential":
        assert np.allclose(f[:, 2], pose["fzi"][:, 2], atol=1e-6)


def test_full_lp_matches_null_space_formulation_with_interior_point(pose: dict) -> None:
    """Same optimum from f = f0 + N z (balance eliminated), solved by HiGHS' IPM."""
    mu_s = 1.0
    sol = force_lp(pose["tg"], pose["jac"], pose["tm"], pose["p"], pose["c"], pose["w"], mu_s)
    g = grasp(pose["p"], pose["c"])
    f0 = pose["fzi"].ravel()
    big_n = null_space(g)  # (3C, k)
    c_count = len(pose["p"])
    k = big_n.shape[1]
    jt = np.zeros((c_count * 6, 3 * c_count))
    for i in range(c_count):
        jt[6 * i:6 * i + 6, 3 * i:3 * i + 3] = (pose["jac"][i].T / pose["tm"][i][:, None])
    g0 = (pose["tg"] / pose["tm"]).ravel() - jt @ f0  # ratio at z = 0
    a_tau = -jt @ big_n  # ratio = g0 + a_tau z
    mu_c = mu_s / np.sqrt(2)
    rows = []
    for i in range(c_count):
        for comp in (0, 1):
            for s in (1.0, -1.0):
                r = np.zeros(3 * c_count)
                r[3 * i + comp], r[3 * i + 2] = s, -mu_c
                rows.append(r)
        r = np.zeros(3 * c_count)
        r[3 * i + 2] = -1.0
        rows.append(r)
    fr = np.array(rows)
    a_ub = np.vstack([np.hstack([a_tau, -np.ones((len(g0), 1))]),
                      np.hstack([-a_tau, -np.ones((len(g0), 1))]),
                      np.hstack([fr @ big_n, np.zeros((len(fr), 1))])])
    b_ub = np.concatenate([-g0, g0, -fr @ f0])
    cost = np.zeros(k + 1)
    cost[-1] = 1.0
    res = linprog(cost, A_ub=a_ub, b_ub=b_ub, bounds=[(None, None)] * (k + 1),
                  method="highs-ipm")
    assert res.status == 0
    assert res.fun == pytest.approx(sol.t, abs=1e-6)


def test_workspace_equals_linprog(pose: dict) -> None:
    ws = LPWorkspace()
    for scale in (1.0, 1.05, 0.95, 1.1):
        tg = pose["tg"] * scale
        m = build_lp(tg, pose["jac"], pose["tm"], pose["p"], pose["c"], pose["w"], 1.0, "full")
        a = solve_lp(m, tg, pose["jac"], pose["tm"])
        b = ws.solve(m, tg, pose["jac"], pose["tm"])
        assert b.objective == pytest.approx(a.objective, abs=1e-9)
        assert np.allclose(b.y_eq, a.y_eq, atol=1e-8)


def test_infeasible_lp_is_flagged_not_raised(pose: dict) -> None:
    # normal forces that balance the weight but not the moments, and no friction to fix it
    fz = np.full(len(pose["p"]), pose["w"] / len(pose["p"]))
    sol = force_lp(pose["tg"], pose["jac"], pose["tm"], pose["p"], pose["c"], pose["w"], 0.0,
                   "tangential", fz)
    assert sol.status == "infeasible"
    assert "infeasible" in sol.reason
    assert np.isnan(sol.t)
    ws_sol = LPWorkspace().solve(build_lp(pose["tg"], pose["jac"], pose["tm"], pose["p"],
                                          pose["c"], pose["w"], 0.0, "tangential", fz),
                                 pose["tg"], pose["jac"], pose["tm"])
    assert ws_sol.status == "infeasible"


def test_single_leg_torque_ratio_is_v_shaped_in_fx(athlete: Robot) -> None:
    """Thesis §6.2.1 / Table 6.1: max ratio vs radial f_x at f_z = W/6 is a V whose minimum
    (two joints equal) is found by a one-leg LP; lateral f_y does not load the pitch joints."""
    base, q = driving_pose(athlete)
    kin = leg_kinematics(athlete, base, q[None])
    leg = 1  # leg 2: radial = +y world
    tg, jac = kin.gravity_torque_nm[0, leg], kin.jacobian[0, leg]
    tm = athlete.tau_max_nm[:6]
    fz = athlete.weight_n / 6
    fx = np.linspace(-400, 400, 801)
    f = np.stack([np.zeros_like(fx), fx, np.full_like(fx, fz)], axis=1)
    ratios = np.abs(tg[None] - f @ jac) / tm
    vmax = ratios.max(axis=1)
    k = int(np.argmin(vmax))
    assert 0 < k < len(fx) - 1 and fx[k] != 0
    assert np.all(np.diff(vmax[:k]) < 0) and np.all(np.diff(vmax[k + 1:]) > 0)  # a V
    top2 = np.sort(ratios[k])[-2:]
    assert top2[1] - top2[0] < 0.01  # two joints equalise at the minimum
    # one-leg LP: min t s.t. +-(tg - J^T f)/tm <= t, f = (0, fx, fz)
    col = jac[1] / tm
    g = tg / tm - jac[2] * fz / tm
    res = linprog([0, 1], A_ub=np.vstack([np.stack([-col, -np.ones(6)], 1),
                                         np.stack([col, -np.ones(6)], 1)]),
                  b_ub=np.concatenate([-g, g]), bounds=[(None, None), (None, None)],
                  method="highs")
    assert res.fun == pytest.approx(vmax.min(), abs=2e-3)
    assert vmax.min() < vmax[len(fx) // 2]  # f_x = 0 is not optimal
    # pitch joints (HP, KP, AP) have axes along the leg's lateral direction (world x here)
    assert np.allclose(jac[0, [1, 2, 4]], 0.0, atol=1e-12)
