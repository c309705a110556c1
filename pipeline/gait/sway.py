"""Zero-interaction sway optimisation by SQP (thesis ch. 4, eqs. 4.5-4.11, §4.6).

In: a robot, a reference :class:`~pipeline.gait.skeleton.GaitPlan` (its footfalls are kept), a DOF
subset of (x, y, z, roll, pitch, yaw) (default x, y, yaw as in §4.5.4), the granularity
(``"lift"``: one pose per step with the stepping leg at its lift waypoint; ``"lift_drop"``: a
second optimisation with it at the drop waypoint, §4.6) and the cost (zero-interaction torque
ratios, or an LP optimum from :mod:`pipeline.gait.swaylp`). Out: :class:`SwayResult` -- the sway
plan (kind ``"sway"``; a body shift to each optimal pose, then the step) and one
:class:`StepOptimum` per optimisation.

Per step (epigraph form, eqs. 4.5-4.8): minimise t over X = (offset, t) subject to
t - tau_j/tau_max,j >= 0 and t + tau_j/tau_max,j >= 0 for every joint of the loaded legs, joint
limits of every leg and of the stepping leg at its other essential waypoints (initial footfall,
lift, drop, target; §4.6), knee reach (c2 <= 0.98) and SSM >= ``min_ssm_m`` (every support edge),
solved by SciPy's SLSQP from the reference pose (the initial guess, §4.4), with the analytic
gradients of :mod:`pipeline.gait.stepproblem` or SLSQP's own finite differences
(``gradient="fd"``). The eq. 4.7 bound t <= 1 is not imposed, so a saturating step still gets its
best pose (and is reported > 100 %). A step whose optimum is infeasible or worse than the
reference keeps the reference pose and is flagged.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from pipeline.errors import UnreachableError
from pipeline.gait.errors import GaitPlanningError
from pipeline.gait.reference import CHECK_FRACTIONS
from pipeline.gait.skeleton import GaitPlan, Move, MoveKind, Waypoint, sample_move
from pipeline.gait.stepproblem import StepEval, StepProblem, check_dofs, offset_pose
from pipeline.gait.swayreach import (
    backed_off,
    moves_at_unreachable,
    reach_waypoints,
    steps_to_back_off,
)
from pipeline.robot.ik import solve_ik, solve_ik_reachable
from pipeline.robot.model import Robot

Granularity = Literal["lift", "lift_drop"]
DEFAULT_DOFS = ("x", "y", "yaw")
TRANSLATION_BOUND_M = 0.4
ROTATION_BOUND_RAD = 0.35
FEAS_TOL = 1e-6
FOOT_TOL_M = 1e-6
RESTARTS = 3


def stalled(cache: EvalCache, cost_ref: float) -> bool:
    """True if no feasible point better than the reference (by 1e-3) has been seen."""
    return cache.best is None or cache.best[0] > cost_ref - 1e-3


@dataclass(frozen=True)
class StepOptimum:
    """Result of one step optimisation. offset (6,) = dx dy dz droll dpitch dyaw (m, rad);
    cost_ref / cost_opt: max torque ratio of the loaded legs at the reference / optimal pose;
    status ``"optimal"``, ``"reference"`` (kept the reference pose; see ``reason``)."""

    step: int
    leg: int
    waypoint: str
    offset: np.ndarray
    cost_ref: float
    cost_opt: float
    status: str
    reason: str
    nit: int
    nfev: int
    wall_s: float


@dataclass(frozen=True)
class SwayResult:
    """The sway plan and its per-step optima (``optima[k]`` for step k+1; two per step with
    ``lift_drop``, lift first)."""

    plan: GaitPlan
    optima: tuple[StepOptimum, ...]
    dofs: tuple[str, ...]
    granularity: str
    cost: str
    extra: dict[str, float] = field(default_factory=dict)


def step_problems(robot: Robot, ref: GaitPlan, step: int, dofs: tuple[str, ...],
                  granularity: Granularity, min_ssm_m: float) -> list[StepProblem]:
    """The offset problem(s) of 1-based ``step`` of ``ref`` (see module docstring). Where the
    reference body moves during the swing (a logged walk), the drop and goal targets of the
    stepping leg are carried with the body to the lift pose (exact for a translation), and
    the drop problem is posed about the drop's own pose."""
    lift, swing, plant = (m for m in ref.moves if m.step == step and m.kind != "shift")
    leg = lift.leg
    assert leg is not None
    li = leg - 1
    w_i, w_l, w_d, w_g = lift.start, lift.goal, swing.goal, plant.goal

    def leg_q(w: Waypoint) -> np.ndarray:
        return w.q_rad.reshape(robot.n_legs, -1)[li]

    def seen_from(w: Waypoint, base_pose: np.ndarray) -> np.ndarray:
        """The stepping foot's target at ``w`` moved with the body from ``w``'s pose to
        ``base_pose`` (the same where the body does not move during the swing)."""
        if np.array_equal(w.base_pose, base_pose):
            return np.asarray(w.contacts_world_m[li], float)
        rot = Rotation.from_quat(base_pose[3:]) * Rotation.from_quat(w.base_pose[3:]).inv()
        return base_pose[:3] + rot.apply(w.contacts_world_m[li] - w.base_pose[:3])

    base = w_i.base_pose
    if granularity == "lift":
        # the SSM at the drop too (the CoM moves with the swinging leg), on every robot but
        # ATHLETE, whose optima keep it far above the margin on five feet (numbers unchanged)
        return [StepProblem(robot, base, w_l.contacts_world_m, w_l.q_rad, leg, dofs,
                            np.stack([seen_from(w_d, base), w_i.contacts_world_m[li],
                                      seen_from(w_g, base)]),
                            np.stack([leg_q(w_d), leg_q(w_i), leg_q(w_g)]), min_ssm_m,
                            ssm_extra=() if robot.is_default else (0,))]
    return [StepProblem(robot, base, w_l.contacts_world_m, w_l.q_rad, leg, dofs,
                        w_i.contacts_world_m[li][None], leg_q(w_i)[None], min_ssm_m),
            StepProblem(robot, w_d.base_pose, w_d.contacts_world_m, w_d.q_rad, leg, dofs,
                        seen_from(w_g, w_d.base_pose)[None], leg_q(w_g)[None], min_ssm_m)]


class EvalCache:
    """Shared by the SQPs of :mod:`pipeline.gait.sway` and :mod:`pipeline.gait.swaylp`: the last
    evaluation (SLSQP asks for values and Jacobians at the same point) and the best
    feasible point seen so far (cost, offset)."""

    def __init__(self, prob: StepProblem, cost_fn: Callable[[StepEval], float]) -> None:
        self.prob = prob
        self.cost_fn = cost_fn
        self.x: np.ndarray | None = None
        self.val: StepEval | None = None
        self.nfev = 0
        self.best: tuple[float, np.ndarray] | None = None

    def get(self, theta: np.ndarray) -> StepEval:
        if self.x is None or not np.array_equal(theta, self.x):
            self.x = np.array(theta)
            self.val = self.prob.evaluate(theta)
            self.nfev += 1
            if feasibility(self.val) >= -FEAS_TOL:
                c = self.cost_fn(self.val)
                if self.best is None or c < self.best[0]:
                    self.best = (c, self.x.copy())
        assert self.val is not None
        return self.val

    def keep(self, theta: np.ndarray, e: StepEval) -> None:
        """Make ``e``, evaluated earlier at ``theta``, the last evaluation again (an SQP's
        final iterate, not its last rejected trial point), without evaluating anew."""
        self.x, self.val = np.array(theta), e


def offset_bounds(prob: StepProblem, scale: float = 1.0) -> list[tuple[float, float]]:
    """SLSQP bounds of the offset (m, rad), the box scaled by ``scale`` (restarts halve it)."""
    return [(-scale * TRANSLATION_BOUND_M, scale * TRANSLATION_BOUND_M) if i < 3
            else (-scale * ROTATION_BOUND_RAD, scale * ROTATION_BOUND_RAD) for i in prob.dof_idx]


def feasibility(e: StepEval) -> float:
    """Most negative constraint value (limits, reach, SSM, and every foot on its target within
    FOOT_TOL_M); >= -FEAS_TOL is feasible."""
    return float(min(e.limits.min(), e.reach.min(), e.ssm.min(),
                     FOOT_TOL_M - e.foot_residual_m))


def _max_ratio(e: StepEval) -> float:
    return float(np.abs(e.ratio).max())


def optimise_step(prob: StepProblem, step: int, waypoint: str, *, gradient: str = "analytic",
                  maxiter: int = 100, ftol: float = 1e-8) -> StepOptimum:
    """Epigraph SLSQP of one step (module docstring) with zero-interaction torque ratios.

    Near a leg's workspace edge the joint angles vary steeply and SLSQP's linearisation can
    mislead it (it ends infeasible, or with "inequality constraints incompatible"); a run that
    fails without improving on the reference by 1e-3 is restarted inside a box of half the size
    (up to ``RESTARTS`` times), and the best feasible point evaluated is returned.
    """
    t0 = time.perf_counter()
    cache = EvalCache(prob, _max_ratio)
    d = prob.n_dof
    ref = cache.get(np.zeros(d))
    cost_ref = _max_ratio(ref)

    def cons(x: np.ndarray) -> np.ndarray:
        e = cache.get(x[:d])
        t = x[d]
        return np.concatenate([t - e.ratio, t + e.ratio, e.limits, e.reach, e.ssm])

    def cons_jac(x: np.ndarray) -> np.ndarray:
        e = cache.get(x[:d])
        r = len(e.ratio)
        one = np.ones((r, 1))
        rows = [np.hstack([-e.d_ratio, one]), np.hstack([e.d_ratio, one])]
        for g in (e.d_limits, e.d_reach, e.d_ssm):
            rows.append(np.hstack([g, np.zeros((len(g), 1))]))
        return np.vstack(rows)

    c_vec = np.zeros(d + 1)
    c_vec[d] = 1.0
    constraint: dict[str, object] = {"type": "ineq", "fun": cons}
    if gradient == "analytic":
        constraint["jac"] = cons_jac
    nit, success, message, scale = 0, False, "", 1.0
    for _ in range(RESTARTS + 1):
        x0 = np.concatenate([np.zeros(d), [cost_ref]])
        res = minimize(lambda x: float(x[d]), x0,
                       jac=(lambda x: c_vec.copy()) if gradient == "analytic" else None,
                       method="SLSQP", bounds=[*offset_bounds(prob, scale), (0.0, 10.0)],
                       constraints=[constraint], options={"maxiter": maxiter, "ftol": ftol})
        nit += int(res.nit)
        message = str(res.message)
        e = cache.get(res.x[:d])
        success = bool(res.success) and feasibility(e) >= -FEAS_TOL
        if success or not stalled(cache, cost_ref):
            break
        scale *= 0.5
    return finish_step(prob, step, waypoint, cache, cost_ref, success, message, nit, t0)


def finish_step(prob: StepProblem, step: int, waypoint: str, cache: EvalCache,
                cost_ref: float, success: bool, message: str, nit: int, t0: float,
                solver: str = "SLSQP") -> StepOptimum:
    """Pick the final offset: the ``solver``'s optimum if it converged feasibly, else the best
    feasible point evaluated (status ``"improved"``), else the reference pose. Never a pose
    that costs more than the reference (the initial guess, §4.4); a reference pose outside
    the SQP's constraints with no feasible point found keeps the reference pose too."""
    assert cache.x is not None
    final = cache.get(cache.x)
    status, reason = "optimal", ""
    theta, cost = cache.x, cache.cost_fn(final)
    best = cache.best or (float("inf"), np.zeros(prob.n_dof))  # none: keep the reference
    if not success or cost > best[0] + 1e-9:
        cost, theta = best
        status = "improved" if cost < cost_ref - 1e-9 else "reference"
        reason = f"{solver}: {message}; best feasible point evaluated kept"
    if not cost <= cost_ref:
        theta, cost, status = np.zeros(prob.n_dof), cost_ref, "reference"
    return StepOptimum(step=step, leg=prob.leg, waypoint=waypoint,
                       offset=prob.full_offset(np.asarray(theta, float)), cost_ref=cost_ref,
                       cost_opt=float(cost), status=status, reason=reason, nit=nit,
                       nfev=cache.nfev, wall_s=time.perf_counter() - t0)


StepSolver = Callable[[StepProblem, int, str], StepOptimum]


def optimise_sway(robot: Robot, ref: GaitPlan, *, dofs: tuple[str, ...] = DEFAULT_DOFS,
                  granularity: Granularity = "lift", min_ssm_m: float = 0.05,
                  solver: StepSolver | None = None, cost: str = "zero_interaction",
                  kind: str = "sway", steps: list[int] | None = None,
                  progress: Callable[[int, int], None] | None = None) -> SwayResult:
    """Optimise every step of ``ref`` (or only ``steps``) and assemble the sway plan."""
    check_dofs(dofs)
    if granularity not in ("lift", "lift_drop"):
        raise GaitPlanningError(f"granularity must be 'lift' or 'lift_drop', got {granularity!r}")
    solve: StepSolver = solver or (lambda p, s, w: optimise_step(p, s, w))
    n = ref.n_steps
    chosen = list(range(1, n + 1)) if steps is None else steps
    optima: list[StepOptimum] = []
    for i, step in enumerate(chosen):
        probs = step_problems(robot, ref, step, dofs, granularity, min_ssm_m)
        names = ["lift"] if granularity == "lift" else ["lift", "drop"]
        for prob, wp in zip(probs, names, strict=True):
            optima.append(solve(prob, step, wp))
        if progress is not None:
            progress(i + 1, len(chosen))
    plan, optima = repair_sway_plan(robot, ref, optima, granularity, dofs, min_ssm_m, kind=kind)
    return SwayResult(plan=plan, optima=tuple(optima), dofs=tuple(dofs),
                      granularity=granularity, cost=cost)


def assemble_sway_plan(robot: Robot, ref: GaitPlan, optima: list[StepOptimum],
                       granularity: Granularity, kind: str = "sway") -> GaitPlan:
    """The sway plan of :func:`assemble_with_reach` (without its mask)."""
    return assemble_with_reach(robot, ref, optima, granularity, kind)[0]


def assemble_with_reach(robot: Robot, ref: GaitPlan, optima: list[StepOptimum],
                        granularity: Granularity, kind: str = "sway"
                        ) -> tuple[GaitPlan, np.ndarray]:
    """Join the optimal poses by straight body shifts (§4.2, Fig. 4.2); footfalls from ``ref``.

    Moves: for each step a shift to its (lift) pose, lift, swing (to the drop pose: the
    reference's drop pose plus the drop offset with ``lift_drop``, else plus the lift offset;
    where the reference body moves during the swing, as on a logged walk, the reference's
    drop pose unless a drop offset was optimised), plant; then a final shift to the
    reference's final pose. Steps without an optimum keep their reference pose. Also the
    mask (len(moves), L) of the legs that cannot reach their targets at each move's goal
    (:func:`~pipeline.gait.swayreach.reach_waypoints`; they keep the reference's angles).
    """
    per_step: dict[tuple[int, str], np.ndarray] = {(o.step, o.waypoint): o.offset for o in optima}
    poses, likes, labels = [], [], []
    by_step: dict[int, list[Move]] = {}
    for m in ref.moves:  # one pass (a long walk has thousands of moves)
        if m.kind != "shift":
            by_step.setdefault(m.step, []).append(m)
    for step in range(1, ref.n_steps + 1):
        lift, swing, plant = by_step.get(step, [])
        off_l = per_step.get((step, "lift"), np.zeros(6))
        moving = not np.allclose(swing.goal.base_pose, lift.start.base_pose, atol=1e-12)
        carry = np.zeros(6) if moving else off_l  # a logged body move: the reference's drop
        off_d = per_step.get((step, "drop"), carry) if granularity == "lift_drop" else carry
        pose_l = offset_pose(lift.start.base_pose, off_l)
        pose_d = offset_pose(swing.goal.base_pose, off_d)
        poses += [pose_l, pose_l, pose_d, pose_d]
        likes += [lift.start, lift.goal, swing.goal, plant.goal]
        labels.append(lift.leg)
    final = ref.moves[-1].goal
    poses.append(final.base_pose)
    likes.append(final)
    wps, unreach = _waypoints(robot, np.array(poses), likes)
    moves: list[Move] = []
    prev = ref.moves[0].start
    kinds: tuple[MoveKind, ...] = ("lift", "swing", "plant")
    for k, leg in enumerate(labels):
        w = wps[4 * k:4 * k + 4]
        moves.append(Move(index=len(moves), step=k + 1, kind="shift", leg=None, start=prev,
                          goal=w[0]))
        for j, kind_j in enumerate(kinds):
            moves.append(Move(index=len(moves), step=k + 1, kind=kind_j, leg=leg,
                              start=w[j], goal=w[j + 1]))
        prev = w[3]
    moves.append(Move(index=len(moves), step=ref.n_steps, kind="shift", leg=None, start=prev,
                      goal=wps[-1]))
    return GaitPlan(kind=kind, robot_name=ref.robot_name, payload_kg=robot.payload_kg,
                    sequence=ref.sequence, step_length_m=ref.step_length_m,
                    lift_height_m=ref.lift_height_m, moves=tuple(moves),
                    distance_m=ref.distance_m, heading_rad=ref.heading_rad), unreach


Recost = Callable[[StepProblem, np.ndarray], float]


def _zi_recost(prob: StepProblem, theta: np.ndarray) -> float:
    return _max_ratio(prob.evaluate(theta))


def unexecutable_moves(robot: Robot, plan: GaitPlan, steps: set[int] | None = None,
                       fractions: np.ndarray = CHECK_FRACTIONS, batched: bool = True
                       ) -> list[int]:
    """Indices of moves (of ``steps``, default all) whose interpolation
    (:func:`~pipeline.gait.skeleton.sample_move`) reaches a pose the leg IK cannot solve
    within the joint limits: one IK batch over every sample (``batched``), or, the plain
    path, :func:`~pipeline.robot.ik.solve_ik` of each move."""
    moves = [m for m in plan.moves if steps is None or m.step in steps]
    if not moves:
        return []
    samples = [sample_move(m, fractions) for m in moves]
    base = np.concatenate([s[0] for s in samples])
    contacts = np.concatenate([s[1] for s in samples])
    q_ref = np.repeat(np.array([m.start.q_rad for m in moves]), len(fractions), axis=0)
    if not batched:
        bad = []
        for mv, (b, c, _) in zip(moves, samples, strict=True):
            try:
                solve_ik(robot, b, c, mv.start.q_rad)
            except UnreachableError:
                bad.append(mv.index)
        return bad
    _q, ok = solve_ik_reachable(robot, base, contacts, q_ref)  # one batch over every sample
    per_move = np.asarray(ok.reshape(len(moves), len(fractions)).all(axis=1), bool)
    return [mv.index for mv, good in zip(moves, per_move, strict=True) if not good]


def repair_sway_plan(robot: Robot, ref: GaitPlan, optima: list[StepOptimum],
                     granularity: Granularity, dofs: tuple[str, ...], min_ssm_m: float,
                     kind: str = "sway", recost: Recost | None = None,
                     max_rounds: int = 60, batched: bool = True,
                     allow_unreachable: bool = False
                     ) -> tuple[GaitPlan, list[StepOptimum]]:
    """Assemble the sway plan and make every move executable.

    Each optimum is feasible at its waypoints, but the straight body shift between two optima
    (or the swing at a displaced pose) can cross a pose a leg cannot reach (on the assumed
    geometry a foot passing close under its hip-yaw axis). The offset of the step that owns
    the first such move is then halved (after three halvings, or if the halved offset costs
    more than the reference pose: the reference pose; if that still
    fails, the previous step's offset is backed off), its cost re-evaluated with ``recost``
    and its status set to ``"backed_off"``, until every move passes. ``batched``: see
    :func:`unexecutable_moves`.

    First, a step whose optimal pose leaves a leg unable to reach a target its reference pose
    reaches keeps the reference pose (:mod:`pipeline.gait.swayreach`). With
    ``allow_unreachable`` (a slope, where the reference plan flags such waypoints) a target
    the reference pose cannot reach either is left to the caller (those moves are skipped
    here); without, it raises GaitPlanningError.
    """
    fix = recost or _zi_recost
    opt = {(o.step, o.waypoint): o for o in optima}
    plan, unreach = assemble_with_reach(robot, ref, list(opt.values()), granularity, kind)
    if unreach.any():
        at_ref = assemble_with_reach(robot, ref, [], granularity, kind)[1]
        for step, legs in steps_to_back_off(unreach, at_ref).items():
            opt.update({k: backed_off(o, legs) for k, o in opt.items() if k[0] == step})
        plan, unreach = assemble_with_reach(robot, ref, list(opt.values()), granularity, kind)
        if unreach.any() and not allow_unreachable:
            i, li = (int(v[0]) for v in np.nonzero(unreach))
            raise GaitPlanningError(f"sway plan: leg {li + 1} cannot reach its target at move "
                                    f"{i} ({plan.moves[i].label}) even at the reference pose")
    skip = moves_at_unreachable(unreach)
    bad = [i for i in unexecutable_moves(robot, plan, batched=batched) if i not in skip]
    for _ in range(max_rounds):
        if not bad:
            return plan, sorted(opt.values(), key=lambda o: (o.step, o.waypoint != "lift"))
        mv = plan.moves[bad[0]]
        last = mv.index == len(plan.moves) - 1
        wp = "drop" if granularity == "lift_drop" and (mv.kind in ("swing", "plant") or last) \
            else "lift"
        key = (mv.step, wp)
        while key in opt and np.allclose(opt[key].offset, 0.0) and key[0] > 1:
            key = (key[0] - 1, "drop" if granularity == "lift_drop" else "lift")
        if key not in opt or np.allclose(opt[key].offset, 0.0):
            raise GaitPlanningError(f"sway plan: move {mv.index} ({mv.label}, step {mv.step}) "
                                    "is not executable even at the reference poses")
        o = opt[key]
        halvings = int(o.reason.count("halved")) + 1
        new = 0.5 * o.offset if halvings <= 3 else np.zeros(6)
        probs = step_problems(robot, ref, o.step, dofs, granularity, min_ssm_m)
        prob = probs[0 if o.waypoint == "lift" else 1]
        cost = fix(prob, new[list(prob.dof_idx)])
        if not cost <= o.cost_ref:  # halving is not always better than the reference pose
            new, cost = np.zeros(6), o.cost_ref
        opt[key] = dataclasses.replace(
            o, offset=new, cost_opt=float(cost), status="backed_off",
            reason=(o.reason + "; " if o.reason else "") + "offset halved: the straight path "
            f"through move {mv.index} ({mv.label}) crossed an unreachable pose")
        plan, unreach = assemble_with_reach(robot, ref, list(opt.values()), granularity, kind)
        touched = {o.step, o.step + 1}
        still = [i for i in bad if plan.moves[i].step not in touched]
        skip = moves_at_unreachable(unreach)
        bad = sorted(i for i in still + unexecutable_moves(robot, plan, touched, batched=batched)
                     if i not in skip)
    raise GaitPlanningError("sway plan: could not make every move executable")


def _waypoints(robot: Robot, poses: np.ndarray, likes: list[Waypoint]
               ) -> tuple[list[Waypoint], np.ndarray]:
    """Waypoints at ``poses`` (N, 7) with the footfalls and lift heights of ``likes``; joint
    angles from one batched IK call (reference branches from ``likes``), and the mask (N, L)
    of the legs that cannot reach (:func:`~pipeline.gait.swayreach.reach_waypoints`)."""
    contacts = np.array([w.contacts_world_m for w in likes])
    q_ref = np.array([w.q_rad for w in likes])
    try:
        q, bad = solve_ik(robot, poses, contacts, q_ref), np.zeros((len(poses), robot.n_legs), bool)
    except UnreachableError:
        q, bad = reach_waypoints(robot, poses, contacts, q_ref)
    return [Waypoint(base_pose=np.array(p), q_rad=qi, contacts_world_m=w.contacts_world_m,
                     lift_m=w.lift_m) for p, qi, w in zip(poses, q, likes, strict=True)], bad


def plan_sway_gait(robot: Robot, reference_plan: GaitPlan, springs: object = None,
                   dofs: tuple[str, ...] = DEFAULT_DOFS, granularity: Granularity = "lift",
                   min_ssm_m: float = 0.05) -> GaitPlan:
    """The contract entry point: the zero-interaction sway plan of ``reference_plan``.

    ``springs`` is accepted for the contract; the optimisation uses zero-interaction forces
    (§4.3), as the thesis does (the springs only change predicted costs, see ``predict``)."""
    del springs
    return optimise_sway(robot, reference_plan, dofs=dofs, granularity=granularity,
                         min_ssm_m=min_ssm_m).plan
