"""A previous revision of this tree, checked out to run a benchmark beside this one.

In: a git revision. Out: (context manager) the path of a temporary ``git worktree`` of it
(detached, removed afterwards), and the environment that makes a child process import that
tree's packages (``PYTHONPATH``). Shared by ``bench_run.py`` and ``bench_memory.py``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@contextmanager
def previous_tree(rev: str) -> Iterator[Path]:
    """A temporary worktree of revision ``rev`` (``git worktree add --detach``), removed
    (and pruned) on exit. Raises SystemExit naming the revision if git cannot check it out."""
    parent = Path(tempfile.mkdtemp(prefix="bench-prev-"))
    dest = parent / "tree"
    done = subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(dest),
                           rev], capture_output=True, text=True)
    if done.returncode:
        shutil.rmtree(parent, ignore_errors=True)
        raise SystemExit(f"cannot check out {rev!r}: {done.stderr.strip()}")
    try:
        yield dest
    finally:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(dest)],
                       capture_output=True)
        shutil.rmtree(parent, ignore_errors=True)
        subprocess.run(["git", "-C", str(ROOT), "worktree", "prune"], capture_output=True)


def tree_env(tree: Path) -> dict[str, str]:
    """The environment of a child that runs ``tree``'s code (its packages first on the path)."""
    return {**os.environ, "PYTHONPATH": str(tree)}
