"""The null-space LP (thesis ch. 6): physics residuals, an independent formulation, the
single-leg V shape, infeasibility; the persistent workspace against linprog along an SQP
path, across shape changes and an infeasible pose, and its duals against finite differences
of the optimum."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import null_space
from scipy.optimize import linprog

from pipeline.gait.lp import (
    IncrementalLPWorkspace,
    LPSolution,
    LPWorkspace,
    build_lp,
    force_lp,
    solve_lp,
)
from pipeline.gait.reference import plan_reference_gait
from pipeline.gait.stepproblem import DOF_NAMES, StepProblem
from pipeline.gait.sway import step_problems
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


# --- the persistent workspace (the SQP's path) against linprog on a fresh model -------------

def _stance_pose(robot: Robot, offset_m: np.ndarray, step: int = 4) -> dict:
    """All six feet loaded: the start of a lift, the body shifted by ``offset_m`` (3,) with the
    joint angles kept (the feet move with it; still a valid statics problem)."""
    plan = plan_reference_gait(robot, distance_m=1.5)
    w = next(m for m in plan.moves if m.step == step and m.kind == "lift").start
    base = w.base_pose.copy()
    base[:3] += offset_m
    kin = leg_kinematics(robot, base, w.q_rad[None])
    ld = np.ones(robot.n_legs, bool)
    return {"tg": kin.gravity_torque_nm[0], "jac": kin.jacobian[0],
            "tm": robot.tau_max_nm.reshape(6, 6), "p": kin.contact_world_m[0],
            "c": kin.com_world_m[0], "w": robot.weight_n,
            "fzi": zero_interaction_forces(kin.contact_world_m, kin.com_world_m,
                                           robot.weight_n, ld[None])[0]}


def _step_pose(prob: StepProblem, theta: np.ndarray) -> dict:
    """The five loaded feet of a step problem at body offset ``theta`` (as swaylp's LP)."""
    e = prob.evaluate(theta)
    return {"tg": e.tau_grav, "jac": e.jac, "tm": prob.tau_max,
            "p": e.frames.contact[:prob.robot.n_legs][prob.loaded], "c": e.com,
            "w": prob.robot.weight_n, "fzi": e.forces}


@pytest.fixture(scope="module")
def sqp_poses(athlete: Robot) -> list[dict]:
    """A random walk of body offsets of one step (1 cm, 0.5 deg a move, as an SQP's line
    searches visit them), then two far random offsets, then the walk again."""
    prob = step_problems(athlete, plan_reference_gait(athlete, distance_m=1.5), 3,
                         DOF_NAMES, "lift", 0.05)[0]
    rng = np.random.default_rng(7)
    scale = np.array([0.01, 0.01, 0.01, 0.009, 0.009, 0.009])
    walk = np.cumsum(rng.normal(size=(12, 6)) * scale, axis=0)
    far = rng.uniform(-1, 1, size=(2, 6)) * np.array([0.1, 0.1, 0.05, 0.05, 0.05, 0.05])
    return [_step_pose(prob, t) for t in np.concatenate([walk, far, walk[::-1]])]


def _lp(p: dict, variant: str, workspace: LPWorkspace | None = None, mu_s: float = 1.0,
        fz: np.ndarray | None = None) -> LPSolution:
    fz = p["fzi"][:, 2] if fz is None else fz
    return force_lp(p["tg"], p["jac"], p["tm"], p["p"], p["c"], p["w"], mu_s, variant,
                    fz if variant == "tangential" else None, workspace=workspace)


def _assert_same_optimum(ws: LPSolution, ref: LPSolution, p: dict, variant: str,
                         mu_s: float = 1.0) -> None:
    """``ws`` is an optimum of the same LP as ``ref`` (linprog): same objective, and its
    forces satisfy every constraint of the LP (balance, friction, no pull, pins, t). The
    forces themselves need not be equal: where the optimum is not unique (another force
    split with the same effort) each solver may end at a different vertex."""
    assert ws.status == ref.status == "optimal"
    assert ws.objective == pytest.approx(ref.objective, abs=1e-7)
    assert ws.t == pytest.approx(ref.t, abs=1e-6)
    f = ws.forces
    wrench = grasp(p["p"], p["c"]) @ f.ravel() - np.array([0, 0, p["w"], 0, 0, 0])
    assert np.abs(wrench).max() < 1e-6 * p["w"]
    assert np.all(f[:, 2] >= -1e-7)
    assert np.all(np.abs(f[:, :2]) <= mu_s / np.sqrt(2) * f[:, 2][:, None] + 1e-6)
    ratio = np.abs(p["tg"] - np.einsum("cij,ci->cj", p["jac"], f)) / p["tm"]
    assert ratio.max() == pytest.approx(ws.t, abs=1e-12)
    if variant == "tangential":
        assert np.allclose(f[:, 2], p["fzi"][:, 2], atol=1e-7)


WORKSPACES = [LPWorkspace, IncrementalLPWorkspace]


@pytest.mark.parametrize("workspace", WORKSPACES)
@pytest.mark.parametrize("variant", ["full", "tangential"])
def test_workspace_follows_linprog_along_an_sqp_path(sqp_poses: list[dict], variant: str,
                                                      workspace: type[LPWorkspace]) -> None:
    ws = workspace()
    for p in sqp_poses:
        _assert_same_optimum(_lp(p, variant, ws), _lp(p, variant), p, variant)


@pytest.mark.parametrize("workspace", WORKSPACES)
@pytest.mark.parametrize("variant", ["full", "tangential"])
def test_workspace_across_shape_changes_and_an_infeasible_pose(
        athlete: Robot, sqp_poses: list[dict], variant: str, workspace: type[LPWorkspace]
) -> None:
    """C = 5 -> 6 -> 5 loaded feet, then an infeasible LP (tangential: normal forces that do
    not carry the weight; full: the CoM moved 5 m out of the support), then feasible poses
    again: each answer is linprog's."""
    six = [_stance_pose(athlete, np.array([dx, -dx, 0.0])) for dx in (0.0, 0.02, -0.03)]
    ws = workspace()
    for p in sqp_poses[:3] + six + sqp_poses[3:6]:
        _assert_same_optimum(_lp(p, variant, ws), _lp(p, variant), p, variant)
    bad = dict(sqp_poses[6])
    if variant == "tangential":
        bad["fzi"] = bad["fzi"] * 1.5
    else:
        bad["c"] = bad["c"] + np.array([5.0, 0.0, 0.0])
    got = _lp(bad, variant, ws)
    assert got.status == _lp(bad, variant).status == "infeasible"
    assert np.isnan(got.t) and got.y_ub.size == 0
    for p in sqp_poses[7:10] + six[:1] + sqp_poses[10:12]:
        _assert_same_optimum(_lp(p, variant, ws), _lp(p, variant), p, variant)


@pytest.mark.parametrize("workspace", WORKSPACES)
def test_workspace_friction_change_keeps_the_shape(sqp_poses: list[dict],
                                                   workspace: type[LPWorkspace]) -> None:
    """mu_s changes the friction rows' coefficients but not the shape: the warm start from
    the previous basis still ends at linprog's optimum."""
    ws = workspace()
    for p, mu_s in zip(sqp_poses[:6], (1.0, 0.4, 0.4, 1.0, 0.7, 0.0), strict=True):
        sol = _lp(p, "full", ws, mu_s=mu_s)
        ref = _lp(p, "full", mu_s=mu_s)
        _assert_same_optimum(sol, ref, p, "full", mu_s)


def _null_fz(p: dict) -> np.ndarray:
    """(C,) a unit change of the normal forces that keeps sum f_z and the x, y moments of
    the normal forces about the CoM (the balance rows f_z enters) unchanged."""
    r = p["p"] - p["c"]
    return null_space(np.stack([np.ones(len(r)), r[:, 1], r[:, 0]]))[:, 0]


@pytest.mark.parametrize("workspace", WORKSPACES)
@pytest.mark.parametrize("variant", ["full", "tangential"])
def test_workspace_duals_are_the_optimum_s_derivatives(sqp_poses: list[dict], variant: str,
                                                       workspace: type[LPWorkspace]) -> None:
    """Envelope theorem, as swaylp's gradient uses the duals: along a random change of
    tau_g, J, the contacts, the CoM (and, tangential, of the pinned f_z within the balance
    rows), d objective = (y2 - y1) . (d tau_g - dJ^T f) / tau_max
    - y_eq[3:] . sum_i (dp_i - dc) x f_i + (y_lo + y_hi)[f_z] . d f_z; full variant: and
    d objective / d W = y_eq[2]. Checked against central differences of linprog's optimum
    on a fresh model at each side. J changes only where it is not a structural zero (HiGHS
    drops matrix entries below 1e-9, swaylp's dJ is zero there too). With f_z pinned the
    contacts and the CoM stay: moving them horizontally changes the x, y moments of the
    pinned normal forces, which the tangential ones cannot balance on flat ground
    (infeasible), and vertically the optimum has a kink (those moment rows' duals are not
    unique; the pins carry them)."""
    rng = np.random.default_rng(3)
    ws = workspace()
    tangential = variant == "tangential"
    for p in sqp_poses[:4]:
        sol = _lp(p, variant, ws)
        c_count, n = p["tg"].shape
        rows = c_count * n
        moved = 0.0 if tangential else 1.0
        d = {"tg": rng.normal(size=p["tg"].shape) * 0.01 * p["tm"],
             "jac": rng.normal(size=p["jac"].shape) * 1e-3 * (np.abs(p["jac"]) > 1e-6),
             "p": rng.normal(size=(c_count, 3)) * 1e-3 * moved,
             "c": rng.normal(size=3) * 1e-3 * moved, "fz": _null_fz(p) * 10.0 * tangential}
        f = sol.forces
        d_tau = d["tg"] - np.einsum("cij,ci->cj", d["jac"], f)
        y1, y2 = sol.y_ub[:rows], sol.y_ub[rows:2 * rows]
        zc = 1 + 3 * np.arange(c_count) + 2
        predicted = ((y2 - y1) @ (d_tau / p["tm"]).ravel()
                     - sol.y_eq[3:] @ np.cross(d["p"] - d["c"], f).sum(axis=0)
                     + (sol.y_lo + sol.y_hi)[zc] @ d["fz"])

        def at(h: float, p: dict = p, d: dict = d) -> float:
            q = {k: p[k] + h * d[k] for k in ("tg", "jac", "p", "c")}
            q.update(tm=p["tm"], w=p["w"], fzi=p["fzi"])
            return _lp(q, variant, fz=p["fzi"][:, 2] + h * d["fz"]).objective

        h = 1e-4
        numeric = (at(h) - at(-h)) / (2 * h)
        assert predicted == pytest.approx(numeric, rel=1e-4, abs=1e-7)
        if variant == "full":
            dw = 10.0
            q = dict(p, w=p["w"] + dw)
            qm = dict(p, w=p["w"] - dw)
            assert sol.y_eq[2] == pytest.approx(
                (_lp(q, variant).objective - _lp(qm, variant).objective) / (2 * dw),
                rel=1e-4, abs=1e-10)
