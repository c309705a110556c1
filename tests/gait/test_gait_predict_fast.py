"""The batched prediction path (one IK batch per executability check, a step's problems and
zero-interaction optimum shared by the sway approaches, lazy derivatives) against the plain
path it replaced (``fast=False``), on a 4-step walk with springs, every approach: the same
per-step and per-move peaks, optima and schedules."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.gait.footfalls import WalkPrediction, predict_walk, walk_footfalls_from_plan
from pipeline.gait.reference import plan_reference_gait
from pipeline.robot.model import Robot
from pipeline.simulate.plans import first_steps
from pipeline.statics.springs import Springs

TOL = 1e-3
"""0.1 torque-ratio point: the equivalence asked of the fast path, per step and approach."""


@pytest.fixture(scope="module")
def both(athlete: Robot) -> tuple[WalkPrediction, WalkPrediction]:
    walk = walk_footfalls_from_plan(first_steps(plan_reference_gait(athlete), 4))
    springs = Springs.uniform(athlete.n_legs)
    return tuple(predict_walk(athlete, walk, springs=springs, workers=2, fast=fast)
                 for fast in (True, False))  # type: ignore[return-value]


def test_fast_path_gives_the_plain_paths_step_peaks(both: tuple[WalkPrediction, ...]) -> None:
    fast, plain = both
    assert fast.approaches.keys() == plain.approaches.keys() and len(fast.approaches) == 6
    for name, a in fast.approaches.items():
        b = plain.approaches[name]
        pa = np.array([r["peak_tau_ratio"] for r in a.steps], float)
        pb = np.array([r["peak_tau_ratio"] for r in b.steps], float)
        assert len(pa) == 4 and np.isfinite(pb).all()
        assert np.abs(pa - pb).max() <= TOL, name
        assert [r["critical_joint"] for r in a.steps] == [r["critical_joint"] for r in b.steps]
        ma = np.array([m["max_tau_ratio"] for m in a.moves], float)
        mb = np.array([m["max_tau_ratio"] for m in b.moves], float)
        np.testing.assert_allclose(ma, mb, atol=TOL, err_msg=name)
        assert a.infeasible == b.infeasible


def test_fast_path_gives_the_plain_paths_optima(both: tuple[WalkPrediction, ...]) -> None:
    fast, plain = both
    assert [s.to_dict() for s in fast.step_schedules] == [s.to_dict()
                                                          for s in plain.step_schedules]
    for name in ("sway", "sway_tangential_lp", "sway_full_lp"):
        oa = fast.prediction.approaches[name].optima
        ob = plain.prediction.approaches[name].optima
        assert [(o.step, o.status) for o in oa] == [(o.step, o.status) for o in ob]
        np.testing.assert_allclose([o.offset for o in oa], [o.offset for o in ob], atol=1e-9)
        np.testing.assert_allclose([o.cost_opt for o in oa], [o.cost_opt for o in ob],
                                   atol=1e-9)
