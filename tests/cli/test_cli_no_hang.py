"""Inputs that would block a reader forever (a named pipe, a device) are refused at once, by
every command, with one line: run as a user would, through the console script, under a
timeout (a regression is a failed test, not a hung suite)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
TIMEOUT_S = 60.0


def swaylab(*argv: str | Path, cwd: Path) -> tuple[int, list[str], float]:
    """Run ``swaylab ARGV`` in a subprocess; (exit code, stderr lines, seconds)."""
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "pipeline.cli.main", *map(str, argv)],
                          cwd=cwd, capture_output=True, text=True, timeout=TIMEOUT_S,
                          env={**os.environ, "PYTHONPATH": str(SAMPLES.parent)})
    return done.returncode, done.stderr.strip().splitlines(), time.perf_counter() - t0


@pytest.fixture
def fifo(tmp_path: Path) -> Path:
    path = tmp_path / "fifo.mcap"
    os.mkfifo(path)
    return path


@pytest.mark.parametrize("argv", [
    ["batch", "{fifo}", "-o", "D"],
    ["batch", "/dev/zero", "-o", "D"],
    ["run", "--springs", "{fifo}", "--reference", "{walk}", "-o", "D"],
    ["estimate", "{walk}", "--springs", "/dev/zero", "-o", "D"],
    ["calibrate", "{fifo}", "-o", "s.toml"],
    ["export", "{walk}", "--springs", "{fifo}", "-o", "e.mcap"],
], ids=["batch-fifo", "batch-dev-zero", "run-springs-fifo", "estimate-springs-device",
        "calibrate-fifo", "export-springs-fifo"])
def test_a_pipe_or_device_input_is_refused_at_once(argv: list[str], fifo: Path,
                                                   tmp_path: Path) -> None:
    args = [a.format(fifo=fifo, walk=SAMPLES / "walk_reference.mcap") for a in argv]
    rc, lines, _ = swaylab(*args, cwd=tmp_path)
    assert rc == 1 and len(lines) == 1, lines
    what = "a character device" if "/dev/zero" in args else "a named pipe (FIFO)"
    assert lines[0].startswith("swaylab: error: ") and what in lines[0], lines
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fifo.mcap"]  # nothing written
