"""Jobs run in forked worker processes, their results handed back in the order the jobs came.

In: an iterator of jobs (zero-argument callables, made one after another in this process:
making job k+1 may use what making job k found, as a windowed estimate chains its windows'
start poses) and a worker count. Out: the jobs' results, in job order.

How: each job runs in a child forked for it (its inputs are the parent's memory at the fork,
nothing is serialised on the way in); the child sends the (small) result back through a pipe
and exits. At most ``workers`` children run at once; the next job is made while they run.
A child that fails or dies sends no result: its job is then run again in this process, which
raises the job's own error (the jobs are deterministic) or returns its result. ``workers``
<= 1, or a platform without ``fork``, runs every job here, in turn. Children still running
when the caller stops (an error, Ctrl-C) are terminated.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections import deque
from collections.abc import Callable, Iterator
from multiprocessing.connection import Connection
from typing import Any, TypeVar

T = TypeVar("T")

MAX_WORKERS = 2
"""Most children at once: each holds one window's arrays (bounded memory)."""


def can_fork() -> bool:
    """Whether jobs can run in forked children here (Linux; not inside a pool's worker,
    whose pool already spreads the work over the cores)."""
    return (sys.platform.startswith("linux")
            and "fork" in multiprocessing.get_all_start_methods()
            and multiprocessing.parent_process() is None)


def default_workers() -> int:
    """Workers to use by default: the usable cores, at most :data:`MAX_WORKERS` (1 where
    :func:`can_fork` is False)."""
    if not can_fork():
        return 1
    return max(1, min(MAX_WORKERS, len(os.sched_getaffinity(0))))


def _child(job: Callable[[], Any], conn: Connection) -> None:
    """The child's body: run the job, send ("ok", result) or ("failed", None)."""
    try:
        result = job()
    except BaseException:  # the parent runs the job again and raises its error
        conn.send(("failed", None))
    else:
        conn.send(("ok", result))
    finally:
        conn.close()


def in_order(jobs: Iterator[Callable[[], T]], workers: int) -> Iterator[T]:
    """The results of ``jobs`` in order (module docstring)."""
    if workers <= 1 or not can_fork():
        for job in jobs:
            yield job()
        return
    ctx = multiprocessing.get_context("fork")
    running: deque[tuple[Callable[[], T], Any, Connection]] = deque()
    try:
        for job in jobs:
            if len(running) >= workers:
                yield _collect(running.popleft())
            recv, send = ctx.Pipe(duplex=False)
            sys.stdout.flush()  # the child flushes its copies of these when it ends
            sys.stderr.flush()
            proc = ctx.Process(target=_child, args=(job, send), daemon=True)
            proc.start()
            send.close()
            running.append((job, proc, recv))
        while running:
            yield _collect(running.popleft())
    finally:
        for _job, proc, recv in running:
            proc.terminate()
            proc.join()
            recv.close()


def _collect(entry: tuple[Callable[[], T], Any, Connection]) -> T:
    """The result of a running child (waited for), or of its job run here."""
    job, proc, recv = entry
    try:
        status, result = recv.recv()
    except EOFError:  # the child died without a word
        status, result = "failed", None
    finally:
        recv.close()
        proc.join()
    return result if status == "ok" else job()
