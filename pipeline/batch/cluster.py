"""Where a batch runs: a local Dask cluster of processes, or an existing scheduler.

In: ``scheduler`` (``tcp://HOST:PORT``, or None for a local cluster), the number of workers and
a connection timeout. Out: a connected :class:`distributed.Client` (a context manager closes it
and any local cluster it started).

Local cluster: ``workers`` processes (default: the CPU count) with one thread each (the
estimate's Python parts hold the GIL, so processes, not threads, give parallelism; Dask's nanny
already pins each worker's BLAS/OpenMP pools to one thread), on loopback, no dashboard (the
scheduler's HTTP endpoint on a free port, so concurrent clusters do not collide), quiet logs.
Dask's nanny also sets ``MALLOC_TRIM_THRESHOLD_=65536`` for its workers; the local cluster
leaves glibc's default instead: with the forced trim, every large numpy temporary of the
estimate is unmapped and faulted in again, and two workers estimating at once each ran at
half speed here (12 s instead of 6 s per 10-minute log, measured with plain processes too).
A task whose worker dies is rescheduled on another worker; after ``allowed_failures`` further
deaths Dask gives up with ``KilledWorker`` and the batch reports the log as an error row.
With ``--scheduler`` the cluster's own setting applies.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
from collections.abc import Iterator

import dask
from distributed import Client, LocalCluster

from pipeline.batch.errors import SchedulerError
from pipeline.errors import UsageError

DEFAULT_TIMEOUT_S = 5.0
ALLOWED_FAILURES = 1
"""Worker deaths a log may cause on the local cluster before it is reported (one retry)."""

_ADDRESS = re.compile(r"^(tcp|tls|ucx|inproc)://[^\s/]+(:\d+)?/?$")


def check_address(address: str) -> str:
    """A scheduler address as Dask takes it (``tcp://HOST:PORT``); raises UsageError."""
    if not _ADDRESS.match(address):
        raise UsageError(f"--scheduler {address!r}: expected tcp://HOST:PORT (the address "
                         "`dask scheduler` prints)")
    return address


def default_workers() -> int:
    """Local worker processes by default: the usable CPU count."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None, *,
                timeout_s: float = DEFAULT_TIMEOUT_S) -> Iterator[Client]:
    """A client on a new local cluster (``scheduler`` None) or on ``scheduler``.

    With a scheduler and ``workers`` given, waits (``timeout_s``) until that many workers have
    joined; without ``workers``, until at least one has.

    Raises:
        UsageError: a malformed address or a worker count below 1.
        SchedulerError: no scheduler answers within ``timeout_s``, or no worker joins it.
    """
    if workers is not None and workers < 1:
        raise UsageError(f"--workers {workers}: must be at least 1")
    if scheduler is None:
        with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES,
                              "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}):
            cluster = LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1,
                                   processes=True, host="127.0.0.1", dashboard_address=None,
                                   scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                   silence_logs=logging.ERROR)
        try:
            with Client(cluster) as client:
                yield client
        finally:
            cluster.close()
        return
    address = check_address(scheduler)
    try:
        client = Client(address, timeout=f"{timeout_s}s")
    except (OSError, TimeoutError) as err:
        raise SchedulerError(
            f"--scheduler {address}: no Dask scheduler answered within {timeout_s:g} s "
            f"({type(err).__name__}); check the address, or start one with `dask scheduler`"
        ) from err
    try:
        try:
            client.wait_for_workers(workers or 1, timeout=timeout_s)
        except (OSError, TimeoutError) as err:
            raise SchedulerError(
                f"--scheduler {address}: fewer than {workers or 1} worker(s) joined within "
                f"{timeout_s:g} s; start workers with `dask worker {address}`") from err
        yield client
    finally:
        client.close()
