"""The body shifted while a foot swings (issue 17: no move that did not happen).

Hand-made walks (tests/_walks.py, IK only) whose body moves during each swing, along the
heading or diagonally, are simulated on true springs and estimated: the moves found are the
truth's lift, swing and plant of each leg, in order, each over its true interval -- the body
motion inside a swing is part of that swing, not a shift of its own.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.estimate import estimate
from pipeline.ingest import ingest
from pipeline.robot.model import Robot
from pipeline.simulate import true_springs
from tests._walks import WalkSpec, simulated_walk

WALKS = {
    "shift_during_swing": WalkSpec(schedule="during"),
    "diagonal_during_swing": WalkSpec(legs=(5, 4), schedule="during",
                                      shift_angle_rad=np.radians(40.0), shift_fraction=0.3),
}


@pytest.mark.parametrize("name", list(WALKS))
def test_moves_are_the_truths(tmp_path: Path, athlete: Robot, name: str) -> None:
    springs = true_springs(6, np.random.default_rng(3))
    log, _truth, meta = simulated_walk(tmp_path, name, athlete, WALKS[name], springs)
    est = estimate(ingest(log), athlete, springs=springs)
    truth = meta["moves"]
    assert [(m.kind, m.leg) for m in est.moves] == [(m["kind"], m["leg"] or 0) for m in truth]
    for m, tm in zip(est.moves, truth, strict=True):  # each found within its true move
        mid = 0.5 * (m.t_start + m.t_end)
        assert tm["t_start"] < mid < tm["t_end"], (m, tm)
        assert m.t_end - m.t_start > 0.5 * (tm["t_end"] - tm["t_start"]), (m, tm)
    assert [s.leg for s in est.steps] == list(WALKS[name].legs)
