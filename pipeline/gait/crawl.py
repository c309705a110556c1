"""The body shifted into the next support polygon before each lift (thesis §3.3.1, §3.5.1).

In: a robot, the nominal body poses of a one-leg-at-a-time walk (n+1, 7) (the reference
schedule's b_0..b_n of :mod:`pipeline.gait.reference`), the start joint angles (J,) rad and
footfalls (L, 3) m in {W}, the stepping legs (n,) 1-based, their new footfalls (n, 3) m, the
lift heights (m) and the minimum static stability margin (m). Out: the body pose of every step
(:func:`stable_body_poses`, (n, 7)) and the plan of the walk (:func:`plan_before_lift`): per
step a body ``shift`` into that pose, then ``lift``, ``swing`` and ``plant`` with the body
still, and a last shift to the final nominal pose.

Why. With one of four legs in the air a quadruped stands on a triangle; its CoM projection must
lie inside it (SSM > 0) while the foot is up, and the nominal (centred) body has it on the
diagonal. So before each lift the body translates, keeping its height and attitude, to the
position p_k nearest its nominal one b_k (horizontally) at which the CoM keeps SSM >= ``m``
to every edge of the support polygon of the other legs at every sample of the lift, swing and
plant (:data:`~pipeline.gait.reference.CHECK_FRACTIONS` along each: the CoM moves with the
swinging leg). With c_s(p) = p + r_s the CoM at sample s (r_s from the IK at p) and the edges
(a_e, inward unit normal n_e), the constraints n_e . (p + r_s - a_e) >= m are linear in p:
p_k is the exact solution of that 2-D least-distance problem (:func:`nearest_feasible`, every
vertex of the constraint arrangement tried), iterated to a fixed point because r_s moves a
little with p. During the shifts every foot is down: p_{k-1} and p_k both keep the margin in
the polygon of all feet, which contains both triangles, so the straight shift does too.
A step whose triangle admits no such position raises GaitPlanningError naming the step and leg.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from pipeline.errors import UnreachableError
from pipeline.gait.errors import GaitPlanningError
from pipeline.gait.skeleton import GaitPlan, Move, Waypoint
from pipeline.gait.stability import convex_hull_ccw
from pipeline.robot.ik import solve_ik
from pipeline.robot.kinematics import leg_kinematics
from pipeline.robot.model import Robot

FIXED_POINT_TOL_M = 1e-10
MAX_ITERATIONS = 30
_SWING_FRACTIONS = np.array([0.0, 0.25, 0.5, 0.75, 1.0])


def support_edges(points_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Edge start points (E, 2) and inward unit normals (E, 2) of the convex hull of (K, 2)
    points (counter-clockwise)."""
    hull = points_xy[convex_hull_ccw(points_xy)]
    e = np.roll(hull, -1, axis=0) - hull
    normal = np.stack([-e[:, 1], e[:, 0]], axis=1) / np.linalg.norm(e, axis=1)[:, None]
    return hull, normal


def nearest_feasible(desired_xy: np.ndarray, normals: np.ndarray, bounds: np.ndarray
                     ) -> np.ndarray | None:
    """The point p (2,) nearest ``desired_xy`` with normals (C, 2) @ p >= bounds (C,), or None if
    there is none. Exact: the optimum is the desired point, its projection on one constraint
    line or the meeting point of two, whichever feasible candidate is nearest."""
    d = np.asarray(desired_xy, float)
    g = np.asarray(normals, float)
    b = np.asarray(bounds, float)
    cands = [d[None], d[None] + (b - g @ d)[:, None] * g]  # unit normals: projections
    pairs = np.array(list(combinations(range(len(g)), 2)), dtype=int).reshape(-1, 2)
    a = g[pairs]  # (P, 2, 2)
    det = np.linalg.det(a)
    ok = np.abs(det) > 1e-12
    if ok.any():
        cands.append(np.linalg.solve(a[ok], b[pairs[ok]][..., None])[..., 0])
    pts = np.concatenate(cands)
    slack = pts @ g.T - b[None]
    feasible = pts[(slack >= -1e-12).all(axis=1)]
    if not len(feasible):
        return None
    return feasible[np.argmin(np.linalg.norm(feasible - d, axis=1))]


def _step_samples(contacts: np.ndarray, leg: int, target: np.ndarray, lift_m: float
                  ) -> np.ndarray:
    """Contact targets (S, L, 3) of the lift, swing and plant of a step (the simulator's
    linear interpolation, :func:`~pipeline.gait.skeleton.sample_move`)."""
    li = leg - 1
    up = np.array([0.0, 0.0, lift_m])
    ends = [contacts[li], contacts[li] + up, target + up, target]
    path = [ends[j] + s * (ends[j + 1] - ends[j]) for j in range(3) for s in _SWING_FRACTIONS]
    out = np.repeat(contacts[None], len(path), axis=0)
    out[:, li] = np.array(path)
    return out


def stable_body_poses(robot: Robot, nominal: np.ndarray, q0: np.ndarray, contacts0: np.ndarray,
                      legs: list[int], targets: np.ndarray, lift_height_m: float | np.ndarray,
                      min_ssm_m: float) -> np.ndarray:
    """Body poses (n, 7) of the steps (module docstring): ``nominal`` rows 0..n-1 moved
    horizontally to the nearest position keeping SSM >= ``min_ssm_m``."""
    n = len(legs)
    heights = np.broadcast_to(np.asarray(lift_height_m, float), (n,))
    foot = np.array(contacts0, dtype=float)
    samples, edges = [], []
    for k, leg in enumerate(legs):
        samples.append(_step_samples(foot, leg, targets[k], float(heights[k])))
        others = np.delete(foot, leg - 1, axis=0)[:, :2]
        if len(others) < 3 or len(convex_hull_ccw(others)) < 3:
            raise GaitPlanningError(f"step {k + 1} (leg {leg}): the other feet span no support "
                                    "polygon")
        edges.append(support_edges(others))
        foot = foot.copy()
        foot[leg - 1] = targets[k]
    n_s = samples[0].shape[0]
    contacts = np.concatenate(samples)  # (n S, L, 3)
    poses = np.array(nominal[:n], dtype=float)
    q_ref = np.array(q0, dtype=float)
    for _ in range(MAX_ITERATIONS):
        bases = np.repeat(poses, n_s, axis=0)
        try:
            q = solve_ik(robot, bases, contacts, q_ref)
        except UnreachableError as err:
            raise _unreachable(robot, poses, contacts, q_ref, legs, n_s, err) from err
        com = leg_kinematics(robot, bases, q, jacobians=False, gravity=False).com_world_m
        r = (com[:, :2] - bases[:, :2]).reshape(n, n_s, 2)
        new = poses.copy()
        for k, leg in enumerate(legs):
            a, nrm = edges[k]
            # n_e . (p + r_s - a_e) >= m for every sample s and edge e
            g = np.tile(nrm, (n_s, 1))
            b = (min_ssm_m + np.einsum("ei,ei->e", nrm, a)[None]
                 - r[k] @ nrm.T).ravel()
            p = nearest_feasible(nominal[k, :2], g, b)
            if p is None:
                raise GaitPlanningError(
                    f"step {k + 1} (leg {leg}): no body position keeps the static stability "
                    f"margin >= {min_ssm_m:.3f} m over the support polygon of the other legs; "
                    "shorten the step length or lower min_ssm_m")
            new[k, :2] = p
        moved = float(np.abs(new[:, :2] - poses[:, :2]).max())
        poses = new
        if moved < FIXED_POINT_TOL_M:
            break
    return poses


def _unreachable(robot: Robot, poses: np.ndarray, contacts: np.ndarray, q_ref: np.ndarray,
                 legs: list[int], n_s: int, err: UnreachableError) -> GaitPlanningError:
    """The first step whose samples the IK cannot reach, named."""
    for k, leg in enumerate(legs):
        rows = slice(k * n_s, (k + 1) * n_s)
        try:
            solve_ik(robot, np.repeat(poses[k:k + 1], n_s, axis=0), contacts[rows], q_ref)
        except UnreachableError as step_err:
            return GaitPlanningError(f"step {k + 1} (leg {leg}) is not reachable: {step_err}; "
                                     "shorten the step length or the lift height")
    return GaitPlanningError(f"a step is not reachable: {err}")


def shift_first(plan: GaitPlan, start: Waypoint) -> GaitPlan:
    """``plan`` (per step lift, swing, plant, shift, of
    :func:`~pipeline.gait.reference.plan_from_footfalls` over the body poses p_1..p_n and the
    final pose) with a first shift from ``start`` into the first step's pose, and every shift
    but the last counted with the step whose lift follows it (the order of the sway plans and
    of the estimate's steps: shift, lift, swing, plant)."""
    first = Move(index=0, step=1, kind="shift", leg=None, start=start, goal=plan.moves[0].start)
    moves = [first]
    last = len(plan.moves) - 1
    for i, m in enumerate(plan.moves):
        step = m.step + 1 if m.kind == "shift" and i != last else m.step
        moves.append(Move(index=len(moves), step=step, kind=m.kind, leg=m.leg, start=m.start,
                          goal=m.goal))
    return GaitPlan(kind=plan.kind, robot_name=plan.robot_name, payload_kg=plan.payload_kg,
                    sequence=plan.sequence, step_length_m=plan.step_length_m,
                    lift_height_m=plan.lift_height_m, moves=tuple(moves),
                    distance_m=plan.distance_m, heading_rad=plan.heading_rad)
