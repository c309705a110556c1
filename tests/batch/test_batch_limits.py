"""A batch never hangs or exhausts the machine: an address where something other than a Dask
scheduler listens is refused within the timeout, local workers are bounded by the CPUs and the
memory (and the bound is said), the scheduler probe accepts a real scheduler and names what
else answers."""

from __future__ import annotations

import http.server
import os
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from distributed import Client

from pipeline.batch.cluster import WORKER_MEMORY_BYTES, local_workers, probe_scheduler
from pipeline.batch.errors import SchedulerError
from tests.batch.conftest import broken_log

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def http_port() -> Iterator[int]:
    """An HTTP server on loopback (it waits for a request line Dask never sends)."""
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
    server.daemon_threads = True
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield int(server.server_address[1])
    finally:
        server.shutdown()
        server.server_close()


def _swaylab(*argv: str | Path, cwd: Path) -> tuple[int, list[str], float]:
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "pipeline.cli.main", *map(str, argv)],
                          cwd=cwd, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    return done.returncode, done.stderr.strip().splitlines(), time.perf_counter() - t0


def test_an_http_server_is_not_a_scheduler(http_port: int, tmp_path: Path) -> None:
    log = broken_log(tmp_path / "walk.mcap")
    rc, lines, seconds = _swaylab("batch", log, "-o", tmp_path / "D", "--scheduler",
                                  f"tcp://127.0.0.1:{http_port}", "--connect-timeout", "2",
                                  cwd=tmp_path)
    assert rc == 1 and len(lines) == 1, lines
    assert f"--scheduler tcp://127.0.0.1:{http_port}: no Dask scheduler answered within 2 s" \
        in lines[0]
    assert seconds < 60 and not (tmp_path / "D").exists()


def test_probe_accepts_a_scheduler_and_names_a_worker(local_client: Client) -> None:
    probe_scheduler(local_client.scheduler.address, 5.0)
    worker = next(iter(local_client.scheduler_info()["workers"]))
    with pytest.raises(SchedulerError, match="answers as Worker, not a Dask scheduler"):
        probe_scheduler(worker, 5.0)


def test_local_workers_are_bounded_by_cpus_and_memory() -> None:
    assert local_workers(None, cpus=2, memory_bytes=64 * 2**30).n == 2
    assert local_workers(1, cpus=2, memory_bytes=64 * 2**30) == local_workers(1, cpus=2,
                                                                              memory_bytes=0)
    many = local_workers(1000, cpus=2, memory_bytes=64 * 2**30)
    assert many.n == 2 and many.note is not None and "--workers 1000 bounded to 2" in many.note
    tight = local_workers(8, cpus=16, memory_bytes=3 * WORKER_MEMORY_BYTES + 1)
    assert tight.n == 3 and "memory" in (tight.note or "")
    assert local_workers(4, cpus=16, memory_bytes=100).n == 1  # at least one


def test_cli_says_when_it_bounds_the_workers(tmp_path: Path) -> None:
    log = broken_log(tmp_path / "walk.mcap")
    rc, lines, _ = _swaylab("batch", log, "-o", tmp_path / "D", "--workers", "1000",
                            cwd=tmp_path)
    cpus = len(os.sched_getaffinity(0))  # the bound: the CPUs, or fewer where memory is short
    note = [ln for ln in lines if "--workers 1000 bounded to" in ln]
    assert len(note) == 1 and f"this machine has {cpus} CPU(s)" in note[0], lines
    assert rc == 1 and not any("internal error" in ln for ln in lines), lines
    assert (tmp_path / "D" / "results.csv").is_file()  # the broken log is an error row
