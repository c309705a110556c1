"""Where a batch runs: a local Dask cluster of processes, or an existing scheduler.

In: ``scheduler`` (``tcp://HOST:PORT``, or None for a local cluster), the number of workers and
a connection timeout. Out: a connected :class:`distributed.Client` (a context manager closes it
and any local cluster it started).

Local cluster: ``workers`` processes (default: the CPU count; never more than the CPUs, nor
than the available memory over :data:`WORKER_MEMORY_BYTES`, :func:`local_workers`) with one
thread each (the
estimate's Python parts hold the GIL, so processes, not threads, give parallelism; Dask's nanny
already pins each worker's BLAS/OpenMP pools to one thread), on loopback, no dashboard (the
scheduler's HTTP endpoint on a free port, so concurrent clusters do not collide), quiet logs.
Dask's nanny also sets ``MALLOC_TRIM_THRESHOLD_=65536`` for its workers; the local cluster
leaves glibc's default instead: with the forced trim, every large numpy temporary of the
estimate is unmapped and faulted in again, and two workers estimating at once each ran at
half speed here (12 s instead of 6 s per 10-minute log, measured with plain processes too).
A task whose worker dies is rescheduled on another worker; after ``allowed_failures`` further
deaths Dask gives up with ``KilledWorker`` and the batch reports the log as an error row.
With ``--scheduler`` the cluster's own setting applies; the address is probed first with Dask's
handshake and an ``identity`` request under the timeout (:func:`probe_scheduler`), so a port
where something else listens is refused in seconds.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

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


WORKER_MEMORY_BYTES = 1536 * 1024 * 1024
"""Memory one local worker may need, bytes (1.5 GiB): the process with the stack imported
(~0.4 GB resident) and the estimate of one log (issue 18's target for a 1-hour log: <= 1 GB)."""


@dataclass(frozen=True)
class WorkerCount:
    """How many local workers to start (``n``) and, when fewer than asked, why (``note``)."""

    n: int
    note: str | None = None


def available_memory_bytes() -> int | None:
    """Memory the system can give new processes now, bytes (None when unknown)."""
    try:
        import psutil  # a dependency of distributed

        return int(psutil.virtual_memory().available)
    except Exception:  # no psutil, or no /proc: unknown
        return None


def local_workers(requested: int | None, *, cpus: int | None = None,
                  memory_bytes: int | None = None) -> WorkerCount:
    """The local worker count: ``requested`` (default: one per CPU) bounded by the CPU count
    (one single-threaded worker per core is what the estimate can use) and by the memory
    available over :data:`WORKER_MEMORY_BYTES` (so the kernel never kills the batch).

    Raises:
        UsageError: ``requested`` below 1.
    """
    if requested is not None and requested < 1:
        raise UsageError(f"--workers {requested}: must be at least 1")
    cpus = default_workers() if cpus is None else cpus
    memory = available_memory_bytes() if memory_bytes is None else memory_bytes
    by_memory = max(1, memory // WORKER_MEMORY_BYTES) if memory is not None else None
    want = cpus if requested is None else requested
    n = min(want, cpus, by_memory or want)
    if n >= want:
        return WorkerCount(n)
    why = [f"{cpus} CPU(s)"]
    if memory is not None:
        why.append(f"{memory / 2**30:.1f} GiB of memory available at "
                   f"{WORKER_MEMORY_BYTES / 2**30:.1f} GiB per worker")
    asked = f"--workers {requested}" if requested is not None else f"{want} workers"
    return WorkerCount(n, f"{asked} bounded to {n} local worker(s): this machine has "
                          f"{' and '.join(why)}")


async def _identity(address: str, timeout_s: float) -> dict[str, Any]:
    from distributed.comm import connect

    comm = await connect(address, timeout=timeout_s)
    try:
        await comm.write({"op": "identity", "reply": True})
        reply = await comm.read()
    finally:
        comm.abort()
    return reply if isinstance(reply, dict) else {}


def probe_scheduler(address: str, timeout_s: float) -> None:
    """Check within ``timeout_s`` that a Dask scheduler answers at ``address``: Dask's
    handshake, then its ``identity`` reply (``type: Scheduler``). Something else listening on
    the port (an HTTP server) would let :class:`distributed.Client` wait for the handshake
    forever (its connect timeout covers only the TCP connection).

    Raises:
        SchedulerError: no answer in time, the connection refused or closed, or not a scheduler.
    """
    try:
        info = asyncio.run(asyncio.wait_for(_identity(address, timeout_s), timeout_s))
    except TimeoutError as err:
        raise SchedulerError(
            f"--scheduler {address}: no Dask scheduler answered within {timeout_s:g} s "
            "(nothing listens there, or something that does not speak Dask's protocol); "
            "check the address, or start one with `dask scheduler`") from err
    except (OSError, ValueError, TypeError) as err:
        raise SchedulerError(
            f"--scheduler {address}: no Dask scheduler answered ({type(err).__name__}: "
            f"{' '.join(str(err).split())[:200]}); check the address, or start one with "
            "`dask scheduler`") from err
    if info.get("type") != "Scheduler":
        what = info.get("type") or "not a Dask server"
        raise SchedulerError(f"--scheduler {address}: that port answers as {what}, not a Dask "
                             "scheduler; give the scheduler's address (`dask scheduler` "
                             "prints it)")


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None, *,
                timeout_s: float = DEFAULT_TIMEOUT_S) -> Iterator[Client]:
    """A client on a new local cluster (``scheduler`` None) or on ``scheduler``.

    Local: ``workers`` processes bounded by the machine (:func:`local_workers`; the caller
    says so when it bounds them). With a scheduler, it is probed first
    (:func:`probe_scheduler`), then with ``workers`` given, waits (``timeout_s``) until that
    many workers have joined; without ``workers``, until at least one has.

    Raises:
        UsageError: a malformed address or a worker count below 1.
        SchedulerError: no scheduler answers within ``timeout_s``, or no worker joins it.
    """
    if workers is not None and workers < 1:
        raise UsageError(f"--workers {workers}: must be at least 1")
    if scheduler is None:
        n = local_workers(workers).n
        with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES,
                              "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1,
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
    probe_scheduler(address, timeout_s)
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
