"""Benchmark of one contact-force LP solve on the poses an SQP visits (ATHLETE, 5 loaded feet).

The sway + LP SQPs (:func:`pipeline.gait.swaylp.optimise_step_lp`) of the first steps of the
default scenario are run once, and the LP inputs of every pose they evaluate are recorded
(about 1000 per variant with the default ``--steps 20``). The sequences are then replayed,
alternating, through:

* ``linprog``: :func:`scipy.optimize.linprog` on a model built anew (:func:`build_lp` +
  :func:`solve_lp`, the path without a workspace);
* ``previous``: the workspace of revision 99476f5 (dense model, compared whole, one
  ``changeCoeff`` per changed entry; kept below as :class:`PreviousLPWorkspace`);
* ``incremental``: :class:`~pipeline.gait.lp.IncrementalLPWorkspace` (the previous one's
  HiGHS calls without the dense matrices);
* ``workspace``: :class:`~pipeline.gait.lp.LPWorkspace` (``passModel`` + ``setBasis``).

Printed per variant: the per-solve time of each (best of ``--repeats`` replays, wall and
CPU), the ratios to ``previous``, and each workspace's largest |objective - linprog's|
(HiGHS' tolerances: ~1e-7) and how many of its answers equal the previous one's bit for bit.

Run: ``python benchmarks/bench_lp.py [--steps 20] [--repeats 5]``. Not a test.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from pipeline.gait.lp import (
    IncrementalLPWorkspace,
    LPModel,
    LPSolution,
    LPWorkspace,
    build_lp,
    force_lp,
    solve_lp,
)
from pipeline.gait.predict import Scenario
from pipeline.gait.reference import plan_reference_gait
from pipeline.gait.stepproblem import StepEval, StepProblem
from pipeline.gait.sway import optimise_step, step_problems
from pipeline.gait.swaylp import optimise_step_lp
from pipeline.robot.model import default_robot

LPArgs = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float, str,
               np.ndarray | None]


class PreviousLPWorkspace:
    """The workspace of revision 99476f5, kept for the comparison only."""

    def __init__(self) -> None:
        import highspy

        from pipeline.gait.lp import _quiet_highs

        self._hs = highspy
        self._quiet = _quiet_highs
        self._h: object | None = None
        self._key: tuple[int, int, int] | None = None
        self._a: np.ndarray | None = None

    def solve(self, model: LPModel, tau_grav: np.ndarray, jac: np.ndarray,
              tau_max: np.ndarray) -> LPSolution:
        from scipy.sparse import csc_matrix

        hs = self._hs
        inf = hs.kHighsInf
        a = np.vstack([model.a_ub, model.a_eq])
        lo = np.concatenate([np.full(len(model.b_ub), -inf), model.b_eq])
        hi = np.concatenate([model.b_ub, model.b_eq])
        cl = np.where(np.isfinite(model.bounds[:, 0]), model.bounds[:, 0], -inf)
        cu = np.where(np.isfinite(model.bounds[:, 1]), model.bounds[:, 1], inf)
        key = (a.shape[0], a.shape[1], int(np.count_nonzero(model.bounds[:, 0] ==
                                                             model.bounds[:, 1])))
        if self._h is None or key != self._key or self._a is None:
            h = self._quiet(hs)
            lp = hs.HighsLp()
            lp.num_col_, lp.num_row_ = a.shape[1], a.shape[0]
            lp.col_cost_, lp.col_lower_, lp.col_upper_ = model.c, cl, cu
            lp.row_lower_, lp.row_upper_ = lo, hi
            sp = csc_matrix(a)
            lp.a_matrix_.format_ = hs.MatrixFormat.kColwise
            lp.a_matrix_.start_, lp.a_matrix_.index_ = sp.indptr, sp.indices
            lp.a_matrix_.value_ = sp.data
            h.passModel(lp)  # type: ignore[attr-defined]
            self._h, self._key, self._a = h, key, a
        else:
            h = self._h
            rr, cc = np.nonzero(a != self._a)
            for r, c, v in zip(rr.tolist(), cc.tolist(), a[rr, cc].tolist(), strict=True):
                h.changeCoeff(r, c, v)  # type: ignore[attr-defined]
            idx = np.arange(len(lo), dtype=np.int32)
            h.changeRowsBounds(len(lo), idx, lo, hi)  # type: ignore[attr-defined]
            cidx = np.arange(len(cl), dtype=np.int32)
            h.changeColsBounds(len(cl), cidx, cl, cu)  # type: ignore[attr-defined]
            self._a = a
        h.run()  # type: ignore[attr-defined]
        if h.getModelStatus() != hs.HighsModelStatus.kOptimal:  # type: ignore[attr-defined]
            self._h = None
            return solve_lp(model, tau_grav, jac, tau_max)  # the infeasible answer
        sol = h.getSolution()  # type: ignore[attr-defined]
        x = np.asarray(sol.col_value)
        row_dual, col_dual = np.asarray(sol.row_dual), np.asarray(sol.col_dual)
        n_ub, c_count = len(model.b_ub), len(tau_grav)
        f = x[1:1 + 3 * c_count].reshape(c_count, 3)
        tau = tau_grav - np.einsum("cij,ci->cj", jac, f)
        with np.errstate(divide="ignore", invalid="ignore"):
            mu = np.where(f[:, 2] > 1e-9, np.hypot(f[:, 0], f[:, 1]) / f[:, 2], np.nan)
        return LPSolution(status="optimal", reason="", t=float(np.abs(tau / tau_max).max()),
                          objective=float(model.c @ x), forces=f, tau=tau, mu_needed=mu, x=x,
                          y_ub=row_dual[:n_ub], y_eq=row_dual[n_ub:], y_lo=col_dual,
                          y_hi=np.zeros_like(col_dual))


def _record(prob: StepProblem, step: int, variant: str, mu_s: float, x0: np.ndarray,
            out: list[LPArgs]) -> None:
    """Run the SQP of ``prob`` and append the LP arguments (those of
    :func:`pipeline.gait.swaylp.lp_at`) of every pose it evaluates."""
    evaluate = prob.evaluate

    def recording(theta: np.ndarray) -> StepEval:
        e = evaluate(theta)
        contacts = e.frames.contact[:prob.robot.n_legs][prob.loaded]
        fz = e.forces[:, 2].copy() if variant == "tangential" else None
        out.append((e.tau_grav, e.jac, prob.tau_max, contacts, e.com, prob.robot.weight_n,
                    mu_s, variant, fz))
        return e

    prob.evaluate = recording  # type: ignore[method-assign]
    try:
        optimise_step_lp(prob, step, "lift", variant=variant, mu_s=mu_s, x0=x0)
    finally:
        del prob.evaluate


def _replay(poses: list[LPArgs], solve: Callable[[LPArgs], LPSolution]
            ) -> tuple[float, float, list[LPSolution]]:
    t, c = time.perf_counter(), time.process_time()
    sols = [solve(a) for a in poses]
    return ((time.perf_counter() - t) / len(poses), (time.process_time() - c) / len(poses),
            sols)


def _solver(name: str) -> Callable[[LPArgs], LPSolution]:
    """The solve of one pose through a new workspace of kind ``name``."""
    if name == "previous":
        old = PreviousLPWorkspace()
        return lambda a: old.solve(build_lp(*a), a[0], a[1], a[2])
    ws = IncrementalLPWorkspace() if name == "incremental" else LPWorkspace()
    return lambda a: force_lp(*a[:9], workspace=ws)


def _same(a: LPSolution, b: LPSolution) -> bool:
    """Bit for bit the same answer (the column duals compared as their sum y_lo + y_hi)."""
    if a.status != "optimal" or b.status != "optimal":
        return a.status == b.status
    return bool(np.array_equal(a.x, b.x) and np.array_equal(a.y_ub, b.y_ub)
                and np.array_equal(a.y_eq, b.y_eq)
                and np.array_equal(a.y_lo + a.y_hi, b.y_lo + b.y_hi))


def main() -> None:
    """Record the poses, replay them, print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20, help="steps of the default scenario")
    ap.add_argument("--repeats", type=int, default=5, help="replays of each workspace")
    args = ap.parse_args()
    robot = default_robot()
    sc = Scenario().for_robot(robot)
    heavy = robot.with_payload(sc.payload)
    ref = plan_reference_gait(heavy, distance_m=sc.distance_m)
    poses: dict[str, list[LPArgs]] = {"full": [], "tangential": []}
    t0 = time.perf_counter()
    for step in range(1, args.steps + 1):
        prob = step_problems(heavy, ref, step, sc.dofs, "lift", sc.ssm_m)[0]
        x0 = optimise_step(prob, step, "lift").offset[list(prob.dof_idx)]
        for variant, out in poses.items():
            _record(prob, step, variant, sc.mu_s, x0, out)
    print(f"recorded the LP poses of the sway + LP SQPs of steps 1..{args.steps} "
          f"({time.perf_counter() - t0:.1f} s): "
          + ", ".join(f"{v} {len(p)}" for v, p in poses.items()))
    for variant, seq in poses.items():
        ref_wall, ref_cpu, ref_sols = _replay(seq, lambda a: force_lp(*a))
        wall: dict[str, list[float]] = {"previous": [], "incremental": [], "workspace": []}
        cpu: dict[str, list[float]] = {k: [] for k in wall}
        sols: dict[str, list[LPSolution]] = {}
        for _ in range(args.repeats):
            for name in wall:
                w, c, sols[name] = _replay(seq, _solver(name))
                wall[name].append(w)
                cpu[name].append(c)
        print(f"\n{variant} LP, {len(seq)} poses, C = {len(seq[0][0])} loaded feet: "
              f"per solve, best of {args.repeats} (wall / CPU ms)")
        print(f"  {'linprog (fresh model)':24s} {1e3 * ref_wall:7.3f} / {1e3 * ref_cpu:7.3f}")
        base = min(wall["previous"])
        for name in wall:
            gap = max((abs(s.objective - r.objective) for s, r in zip(sols[name], ref_sols,
                                                                      strict=True)
                       if s.status == r.status == "optimal"), default=0.0)
            same = sum(_same(s, m) for s, m in zip(sols[name], sols["previous"], strict=True))
            print(f"  {name:24s} {1e3 * min(wall[name]):7.3f} / {1e3 * min(cpu[name]):7.3f}   "
                  f"previous / this {base / min(wall[name]):4.2f}x   linprog / this "
                  f"{ref_wall / min(wall[name]):5.1f}x   max |obj - linprog| {gap:.1e}   "
                  f"= previous bit for bit {same}/{len(seq)}")


if __name__ == "__main__":
    main()
