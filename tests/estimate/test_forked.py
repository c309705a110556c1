"""Jobs in forked workers (what a windowed estimate's windows run in): order, errors, fork."""

from __future__ import annotations

import functools
import os
import time
from collections.abc import Callable, Iterator

import pytest

from pipeline.estimate import forked
from pipeline.estimate.errors import TelemetryValueError

pytestmark = pytest.mark.skipif(not forked.can_fork(), reason="forked workers: Linux only")


def _job(k: int, delay_s: float) -> tuple[int, int]:
    time.sleep(delay_s)
    return k, os.getpid()


def _failing(k: int) -> int:
    raise TelemetryValueError(f"window {k}: too short")


def test_results_in_job_order_from_other_processes() -> None:
    """The first job is the slowest: later ones finish first, yet come back in order; each
    ran in a child (another pid); jobs are made one after another as the results are taken
    (at most ``workers`` ahead)."""
    made: list[int] = []

    def jobs() -> Iterator[Callable[[], tuple[int, int]]]:
        for k in range(5):
            made.append(k)
            yield functools.partial(_job, k, 0.3 if k == 0 else 0.01)

    out = []
    for res in forked.in_order(jobs(), 2):
        out.append(res)
        assert len(made) <= len(out) + 2
    assert [k for k, _ in out] == list(range(5))
    assert all(pid != os.getpid() for _, pid in out)


def test_a_failing_job_raises_its_own_error_here() -> None:
    jobs = (functools.partial(_job, 0, 0.0), functools.partial(_failing, 1))
    got = forked.in_order(iter(jobs), 2)
    assert next(got)[0] == 0
    with pytest.raises(TelemetryValueError, match="window 1: too short"):
        next(got)


def test_one_worker_runs_here() -> None:
    out = list(forked.in_order(iter([functools.partial(_job, k, 0.0) for k in range(3)]), 1))
    assert out == [(0, os.getpid()), (1, os.getpid()), (2, os.getpid())]
