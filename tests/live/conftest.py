"""Fixtures of the live tests: a simulated walk whose payload drives joints over 90 %, its
ROS 2 bag twin, and ``swaylab`` run in this process."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.cli.main import main
from tests.live._procs import PAYLOAD_KG, Run


@pytest.fixture(scope="session")
def walk(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 1-step reference walk, joint states at 100 Hz, 250 kg payload (9 s of data)."""
    d = tmp_path_factory.mktemp("walk")
    path = d / "walk.mcap"
    rc = main(["simulate", "-o", str(path), "--steps", "1", "--payload", PAYLOAD_KG,
               "--joint-rate-hz", "100"])
    assert rc == 0
    return path


@pytest.fixture(scope="session")
def walk_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One step of the walk as a ROS 2 bag directory with mcap storage."""
    d = tmp_path_factory.mktemp("bag")
    path = d / "walk_bag"
    rc = main(["simulate", "-o", str(path), "--format", "ros2-mcap", "--steps", "1",
               "--payload", PAYLOAD_KG, "--joint-rate-hz", "50"])
    assert rc == 0
    return path


@pytest.fixture
def run(capsys: pytest.CaptureFixture[str]) -> Run:
    """``swaylab ARGS`` in this process: (exit code, stdout lines, stderr lines)."""
    def _run(*argv: object) -> tuple[int, list[str], list[str]]:
        rc = main([str(a) for a in argv])
        cap = capsys.readouterr()
        return rc, cap.out.strip().splitlines(), cap.err.strip().splitlines()
    return _run


