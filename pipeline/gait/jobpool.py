"""A pool of forked workers fed job by job as jobs become ready (the prediction's scheduler).

In: the jobs ready at the start, a worker function (module-level, run in the forked
processes, which inherit the parent's memory at the fork), and ``then(job, result)``, run in
the parent on each result, returning the jobs that result makes ready. Out: nothing; ``then``
collects the results.

The parent keeps ``workers`` + :data:`QUEUED` jobs in flight and, whenever one ends, submits
the ready job of the lowest ``rank`` (first come, first served among equal ranks), so a job
that others wait for goes first and the jobs nothing waits for fill the workers around them:
no worker idles while a job is ready. With one worker the jobs run in the parent in the same
order.
An exception in a job is raised in the parent (the pool is then terminated).
"""

from __future__ import annotations

import heapq
import itertools
import multiprocessing
import queue
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

QUEUED = 2
"""Jobs submitted beyond one per worker, so a worker that ends a job starts the next without
waiting for the parent's round trip (tens of ms on a loaded machine, on every job)."""


@dataclass(frozen=True)
class Job:
    """One unit of work: ``kind`` and ``name`` say what (the worker dispatches on them),
    ``rank`` its priority (lower first), ``args`` its inputs (sent to the worker)."""

    kind: str
    name: str
    rank: int
    args: tuple[Any, ...] = field(default=(), compare=False)


def run_jobs(ready: Iterable[Job], work: Callable[[Job], Any],
             then: Callable[[Job, Any], Iterable[Job]], workers: int) -> None:
    """Run ``ready`` and every job ``then`` returns (module docstring)."""
    count = itertools.count()
    heap: list[tuple[int, int, Job]] = []

    def push(jobs: Iterable[Job]) -> None:
        for j in jobs:
            heapq.heappush(heap, (j.rank, next(count), j))

    push(ready)
    if workers <= 1:
        while heap:
            job = heapq.heappop(heap)[2]
            push(then(job, work(job)))
        return
    done: queue.Queue[tuple[Job, bool, Any]] = queue.Queue()
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(workers) as pool:
        running = 0
        while heap or running:
            while heap and running < workers + QUEUED:
                job = heapq.heappop(heap)[2]
                pool.apply_async(work, (job,), callback=_report(done, job, True),
                                 error_callback=_report(done, job, False))
                running += 1
            job, ok, res = done.get()
            running -= 1
            if not ok:
                raise res
            push(then(job, res))


def _report(done: queue.Queue[tuple[Job, bool, Any]], job: Job, ok: bool
            ) -> Callable[[Any], None]:
    """The pool's callback of ``job``: its result (``ok``) or exception onto ``done``."""
    def put(res: Any) -> None:
        done.put((job, ok, res))

    return put
