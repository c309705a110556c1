"""``--payload`` is checked the same way, at parse time, by every command of the analysis."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.cli.main import main

LOG = str(Path(__file__).resolve().parents[2] / "sample_logs" / "walk_reference.mcap")


def _argv(command: str, out: Path) -> list[str]:
    return {
        "estimate": ["estimate", LOG, "-o", str(out / "e")],
        "calibrate": ["calibrate", LOG, "-o", str(out / "s.toml")],
        "export": ["export", LOG, "-o", str(out / "x.mcap")],
        "batch": ["batch", LOG, "-o", str(out / "b")],
        "run": ["run", "--reference", LOG, "-o", str(out / "r")],
    }[command]


@pytest.mark.parametrize("command", ["estimate", "calibrate", "export", "batch", "run"])
@pytest.mark.parametrize("value", ["nan", "inf", "-1", "1e300", "heavy"])
def test_bad_payload_is_a_usage_error_before_any_work(command: str, value: str, tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    assert main([*_argv(command, tmp_path), "--payload", value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--payload" in err[0] and value in err[0]
    assert list(tmp_path.iterdir()) == []
