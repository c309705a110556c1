"""Fixtures of the command-line tests: a small log written the default way, and a runner that
calls ``pipeline.cli.main.main`` and returns (exit code, stderr lines)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from pipeline.cli.main import main
from pipeline.logio import SensorStreams, write_log
from pipeline.logio.synthetic import synthetic_streams

Run = Callable[..., tuple[int, list[str]]]


@pytest.fixture(scope="session")
def cli_streams() -> SensorStreams:
    """2 s of 50 Hz joint states, 100 Hz IMU and 6 + 6 Range messages."""
    return synthetic_streams(duration_s=2.0, rate_hz=50.0, imu_rate_hz=100.0, seed=3)


@pytest.fixture
def log(tmp_path: Path, cli_streams: SensorStreams) -> Path:
    return write_log(cli_streams, tmp_path / "walk.mcap", "mcap")


@pytest.fixture
def run(capsys: pytest.CaptureFixture[str]) -> Run:
    def _run(*argv: str) -> tuple[int, list[str]]:
        rc = main([str(a) for a in argv])
        return rc, capsys.readouterr().err.strip().splitlines()
    return _run


def listing(d: Path) -> list[str]:
    """Names in ``d``, sorted (hidden temporaries included)."""
    return sorted(p.name for p in d.iterdir())
