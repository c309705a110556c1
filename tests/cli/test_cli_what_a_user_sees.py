"""What a user sees on stderr: rates a person can read, and --debug wherever it is typed."""

from __future__ import annotations

import io
import time
from pathlib import Path

import pytest

from pipeline.cli.main import main
from pipeline.cli.progress import MIN_RATE_S, Progress, rate_text


def test_rates_read_sensibly() -> None:
    assert rate_text(3061, 2.8e-5, "") == ""  # instant work: no "107,505,355 /s"
    assert rate_text(0, 10.0, "logs") == ""  # nothing done yet: no "0 logs/s"
    assert rate_text(5, 58.6, "logs") == "11.7 s per log"  # slow work: time per unit
    assert rate_text(3061, 1.0, "msgs") == "3.1 k msgs/s"
    assert rate_text(2_500_000, 1.0, "msgs") == "2.5 M msgs/s"
    assert rate_text(42, 1.0, "") == "42 /s"
    stream = io.StringIO()
    with Progress(3061, "estimate walk.mcap", stream=stream, unit="") as bar:
        bar.set(3061, 3061)
    line = stream.getvalue()
    assert line.count("\n") == 1 and "3061/3061 (100%)" in line and "/s" not in line
    stream = io.StringIO()
    bar = Progress(4, "batch", stream=stream, unit="logs")
    bar.start = time.monotonic() - 4 * MIN_RATE_S
    bar.set(2, 4)
    bar.close()
    assert "2/4 logs ( 50%, 1.0 s per log)" in stream.getvalue()


@pytest.mark.parametrize("where", ["before", "after"])
def test_debug_before_or_after_the_command_shows_the_traceback(
        where: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = str(tmp_path / "missing.mcap")
    argv = ["estimate", missing, "-o", str(tmp_path / "out")]
    argv = ["--debug", *argv] if where == "before" else [*argv, "--debug"]
    with pytest.raises(Exception, match="no such file"):
        main(argv)
    assert main(["estimate", missing, "-o", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("swaylab: error:")
