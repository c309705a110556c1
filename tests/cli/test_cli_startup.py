"""Start-up as a user runs it: ``swaylab --help`` and ``swaylab COMMAND --help`` import none of
the heavy stacks (each case in a fresh interpreter), and the command table lists every command
whose module exists."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline.cli.main import COMMANDS, available_commands

HEAVY = ("numpy", "scipy", "pandas", "matplotlib", "pinocchio", "mcap", "rosbags", "pyarrow",
         "yaml", "zstandard")

PROBE = f"""
import json, sys
from pipeline.cli.main import main
try:
    code = main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
heavy = sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r}))
print(json.dumps({{"code": code, "heavy": heavy}}))
"""


def _probe(*argv: str) -> dict[str, object]:
    done = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True,
                          check=False, timeout=60)
    result: dict[str, object] = json.loads(done.stdout.strip().splitlines()[-1])
    result["stdout"] = done.stdout
    return result


def test_top_level_help_imports_no_heavy_stack() -> None:
    res = _probe("--help")
    assert res["code"] == 0
    assert res["heavy"] == []
    for name in available_commands():
        assert name in str(res["stdout"])


@pytest.mark.parametrize("command", list(COMMANDS))
def test_command_help_imports_no_heavy_stack(command: str) -> None:
    if command not in available_commands():
        pytest.skip(f"pipeline.cli.cmd_{command} is not in this installation")
    res = _probe(command, "--help")
    assert res["code"] == 0
    assert res["heavy"] == []
    assert f"swaylab {command}" in str(res["stdout"])


def test_usage_errors_exit_2_without_importing_the_stacks() -> None:
    for argv in (["nosuchcommand"], ["ingest"], ["ingest", "x.mcap", "--bogus"], []):
        res = _probe(*argv)
        assert res["code"] == 2, argv
        assert res["heavy"] == [], argv


def test_simulate_help_constants_match_the_library() -> None:
    """cmd_simulate keeps light copies of four library constants for --help."""
    from pipeline.cli import cmd_simulate
    from pipeline.simulate import plans, springs_truth

    assert cmd_simulate.GAITS == plans.GAITS
    assert cmd_simulate.DEFAULT_STEPS == plans.DEFAULT_STEPS
    assert cmd_simulate.TIRE_MODELS == springs_truth.TIRE_MODELS
    assert cmd_simulate.DEFAULT_SPREAD == springs_truth.DEFAULT_SPREAD


def test_a_closed_stdout_pipe_is_not_an_error() -> None:
    """``swaylab inspect LOG | head -1``: the reader goes away; no 'internal error', exit 0."""
    log = Path(__file__).resolve().parents[2] / "sample_logs" / "calibration.mcap"
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from pipeline.cli.main import "
                             "main; raise SystemExit(main(['inspect', sys.argv[1]]))", str(log)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # before the child writes a byte
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 0, err
    assert "internal error" not in err and "BrokenPipe" not in err and "Exception" not in err
