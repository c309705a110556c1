"""Clean up on every exit and give outputs the umask's mode.

SIGTERM is delivered for real: a fresh interpreter runs the command with the writer wrapped so
that the process signals itself while its temporary files exist; it must exit 143 leaving the
directory as it was. File modes: every output ingest writes gets 0666 & ~umask.
"""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from tests.cli.conftest import Run, listing

SIGTERM_PROBE = """
import os, signal, sys, time
import {module} as target
original = target.{name}
def wrapped(*args, **kwargs):
    result = original(*args, **kwargs)
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(5)  # the handler interrupts this
    return result
target.{name} = wrapped
{extra}
from pipeline.cli.main import main
sys.exit(main(sys.argv[1:]))
"""


def _terminated(module: str, name: str, argv: list[str], extra: str = ""
                ) -> subprocess.CompletedProcess[str]:
    code = SIGTERM_PROBE.format(module=module, name=name, extra=extra)
    return subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True,
                          check=False, timeout=120)


def test_sigterm_during_in_memory_export_leaves_nothing(tmp_path: Path, log: Path) -> None:
    done = _terminated("pyarrow.parquet", "write_table",
                       ["ingest", str(log), "-o", str(tmp_path / "t.parquet")])
    assert done.returncode == 143, done.stderr
    assert "terminated" in done.stderr and "Traceback" not in done.stderr
    assert listing(tmp_path) == ["walk.mcap"]


def test_sigterm_during_streamed_csv_leaves_nothing(tmp_path: Path, log: Path) -> None:
    """Streamed (the in-memory limit set to 0): the CSV and its sidecar temporaries go."""
    done = _terminated("pipeline.ingest.export", "telemetry_frame",
                       ["ingest", str(log), "-o", str(tmp_path / "t.csv"), "--window-s", "0.5"],
                       extra="import pipeline.ingest.stream as s; s.IN_MEMORY_LOG_BYTES = 0")
    assert done.returncode == 143, done.stderr
    assert listing(tmp_path) == ["walk.mcap"]


def test_sigterm_while_simulate_writes_a_bag_leaves_nothing(tmp_path: Path) -> None:
    done = _terminated("pipeline.logio.write", "_write_ros2",
                       ["simulate", "--steps", "1", "--format", "ros2", "-o",
                        str(tmp_path / "walk")])
    assert done.returncode == 143, done.stderr
    assert listing(tmp_path) == []


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
@pytest.mark.parametrize("ext", [".npz", ".parquet", ".csv"])
def test_ingest_outputs_get_the_umask_mode(tmp_path: Path, run: Run, log: Path, umask: int,
                                           ext: str) -> None:
    old = os.umask(umask)
    try:
        rc, lines = run("ingest", log, "-o", tmp_path / f"t{ext}")
    finally:
        os.umask(old)
    assert rc == 0, lines
    written = [p for p in tmp_path.iterdir() if p.name.startswith("t.")]
    assert len(written) == (2 if ext == ".csv" else 1)
    for path in written:
        assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask, path
