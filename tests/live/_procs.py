"""Helpers of the live tests: the walk's payload and the writer and watcher processes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

REPLAY = Path(__file__).parent / "replay.py"
PAYLOAD_KG = "250"
"""Payload of the simulated walk: the whole-log estimate peaks at about 113 % (knee pitch)
on both of its steps, and a joint crosses 90 % on each."""

Run = Callable[..., tuple[int, list[str], list[str]]]
"""``run(*argv)`` -> (exit code, stdout lines, stderr lines) of ``swaylab ARGV`` in-process."""


def env() -> dict[str, str]:
    """The environment for child processes: this tree's code first."""
    e = dict(os.environ)
    root = str(Path(__file__).resolve().parents[2])
    e["PYTHONPATH"] = root + (os.pathsep + e["PYTHONPATH"] if e.get("PYTHONPATH") else "")
    return e


def replay(src: Path, dst: Path, times: Path, *extra: str) -> subprocess.Popen[bytes]:
    """Start the replaying writer process (:mod:`tests.live.replay`)."""
    return subprocess.Popen([sys.executable, str(REPLAY), str(src), str(dst), "--times",
                             str(times), *extra], env=env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)


def _sigint_default() -> None:
    """In the child before it runs: Ctrl-C (SIGINT) at its default, as in a terminal. A test
    run started in the background by a non-interactive shell ignores SIGINT, every child
    inherits that, and Python then installs no KeyboardInterrupt handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def watcher(*argv: object) -> subprocess.Popen[bytes]:
    """Start ``swaylab watch ARGS`` as a process (stdout and stderr piped; SIGINT at its
    default, :func:`_sigint_default`)."""
    return subprocess.Popen([sys.executable, "-m", "pipeline.cli.main", "watch",
                             *[str(a) for a in argv]], env=env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, preexec_fn=_sigint_default)
