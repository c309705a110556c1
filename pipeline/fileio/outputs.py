"""Safe outputs: check every target before work, write under a temporary name, rename at the end.

In: the paths a command will write, what kind of file each is, the command's inputs and whether
``--overwrite`` was given. Out: checked paths, temporary files and directories that become the
real outputs only when complete, and a clean tree whatever happens (an exception, SIGTERM).

The policy every swaylab command follows:

* Everything is checked before the first byte is written (:func:`check_output_file`,
  :meth:`OutputDir.check`): the parent is an existing directory, the name is not too long, the
  target is not one of the inputs, and an existing target is replaced only with ``overwrite``
  and only when it is an earlier output of the same kind: a file carrying swaylab's marker of
  the same output (:mod:`pipeline.fileio.markers`), a directory whose marker file names the
  same command and lists every file and folder in it. A directory tree, a file the command did
  not make, or a directory holding anything the user added is never replaced (the refusal names
  what is in the way).
* Files are written to ``.NAME.XXXX.tmp`` beside the target and renamed over it when complete
  (:func:`atomic_file`); a directory output is built in ``.NAME.XXXX.tmp/`` and swapped in at the
  end (:class:`OutputDir`), so a partial result is never presented as complete.
* Temporaries are removed on any failure, and on SIGTERM once :func:`install_signal_handlers`
  has run (the CLI does it): SIGTERM raises :class:`Terminated`, so ``finally`` blocks run.
* Final files get the mode the user's umask gives (0644 under umask 022), not mkstemp's 0600.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import shutil
import signal
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from types import FrameType

from pipeline.errors import OutputError
from pipeline.fileio.markers import (
    MARKER_NAME,
    dir_marker_text,
    file_marker,
    foreign_entries,
    listed,
    named,
    read_dir_marker,
)

NAME_MAX = 255
"""Longest file name most file systems accept (bytes)."""

_TEMPS: dict[Path, int] = {}
"""Tracked temporaries -> the pid of the process that made them (only it removes them)."""


class Terminated(BaseException):
    """Raised by the SIGTERM handler so that cleanup code runs; exit code 143."""

    exit_code = 143


KIND_BY_SUFFIX: dict[str, str] = {
    ".mcap": "mcap", ".bag": "ros1", ".parquet": "parquet", ".npz": "npz", ".pdf": "pdf",
    ".png": "png", ".csv": "csv", ".json": "json", ".toml": "toml", ".html": "html",
    ".svg": "svg", ".txt": "text",
}


def kind_of(path: str | Path) -> str:
    """The output kind of ``path`` by its suffix (``"text"`` when unknown)."""
    return KIND_BY_SUFFIX.get(Path(path).suffix.lower(), "text")


def current_umask() -> int:
    """The process umask (read by setting and restoring it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """Mode for a new shared output file: 0o666 less the process umask."""
    return 0o666 & ~current_umask()


def dir_mode() -> int:
    """Mode for a new shared output directory: 0o777 less the process umask."""
    return 0o777 & ~current_umask()


def same_file(a: Path, b: Path) -> bool:
    """``a`` and ``b`` name the same file (by inode when both exist, else by absolute path)."""
    with contextlib.suppress(OSError):
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    return os.path.abspath(a) == os.path.abspath(b)


def inside(child: Path, parent: Path) -> bool:
    """``child`` is ``parent`` or lies below it (symbolic links resolved)."""
    try:
        child.resolve().relative_to(parent.resolve())
    except (ValueError, OSError):
        return False
    return True


def check_parent(path: Path) -> None:
    """The parent of ``path`` must be an existing, writable directory and the name not too long."""
    if len(os.fsencode(path.name)) > NAME_MAX - 20:  # room for the temporary name's affixes
        raise OutputError(f"{path}: the file name is too long ({len(path.name)} characters); "
                          "choose a shorter one")
    parent = path.parent
    probe = parent
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise OutputError(f"{path}: {probe} is a file, not a directory; choose another output")
    if not parent.exists():
        raise OutputError(f"{path}: directory {parent} does not exist; create it first")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{path}: directory {parent} is not writable")


def check_output_file(path: str | Path, *, kind: str | None = None, what: str | None = None,
                      overwrite: bool = False, inputs: Iterable[str | Path] = (),
                      earlier: Callable[[Path], bool] | None = None) -> Path:
    """Check that ``path`` may be written as an output of format ``kind``; return it as a Path.

    An existing file is replaced only with ``overwrite`` and only when it is an earlier output:
    it carries swaylab's marker of format ``kind`` naming ``what`` (any ``what`` if None;
    :mod:`pipeline.fileio.markers`), or ``earlier(path)`` says so where the caller knows better
    (a log whose truth sidecar names it).

    Raises :class:`~pipeline.errors.OutputError` when the parent is missing or a file, the
    name is too long, the target is an input, or it exists and ``overwrite`` is false, or it
    exists and is not an earlier output (a directory, a symlink to elsewhere, a file without
    the marker).
    """
    p = Path(path)
    kind = kind or kind_of(p)
    for src in inputs:
        s = Path(src)
        if same_file(p, s) or (s.is_dir() and inside(p, s)):
            raise OutputError(f"{p} is an input of this command; choose another output")
    check_parent(p)
    if p.is_symlink() and not p.exists():
        raise OutputError(f"{p} is a broken symbolic link; remove it or choose another output")
    if not p.exists():
        return p
    if not overwrite:
        raise OutputError(f"{p} exists; pass --overwrite or choose another output")
    label = what or kind
    if kind == "ros2":
        if earlier is None or not earlier(p):
            raise OutputError(f"{p} exists and is not a ROS 2 bag directory swaylab wrote; "
                              "--overwrite replaces only an earlier output; choose another "
                              "output")
        return p
    if p.is_dir():
        raise OutputError(f"{p} is a directory; --overwrite replaces only an earlier output "
                          "file; choose another output")
    if earlier is not None:
        ours = p.is_file() and earlier(p)
    else:
        found = file_marker(p, kind)
        ours = found is not None and (what is None or found == what)
    if not ours:
        raise OutputError(f"{p} exists and is not an earlier swaylab {label} output (it "
                          "carries no swaylab marker); --overwrite replaces only swaylab's own "
                          "outputs; choose another output")
    return p


def register_temp(path: Path) -> None:
    """Track a temporary file or directory for cleanup on SIGTERM or interpreter exit."""
    _TEMPS[path] = os.getpid()


def discard_temp(path: Path) -> None:
    """Remove ``path`` (file or tree) if it exists and stop tracking it."""
    _TEMPS.pop(path, None)
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def cleanup_temps() -> None:
    """Remove every tracked temporary (called on SIGTERM and at exit)."""
    for path, pid in list(_TEMPS.items()):
        if pid == os.getpid():  # never a forked child's inherited copy of the parent's list
            discard_temp(path)


atexit.register(cleanup_temps)


_HANDLER_PID: list[int] = []
_SIGNALS = tuple(s for s in (signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None)


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    if _HANDLER_PID and os.getpid() != _HANDLER_PID[0]:  # a child forked before the reset
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return
    raise Terminated(f"terminated by signal {signum}")


def _default_signals_in_child() -> None:
    """After fork, in the child: the kernel's default action again.

    A pool worker blocked in a semaphore would otherwise never run a Python-level handler when
    the signal lands on another of its threads (BLAS), and ``Pool.terminate`` would hang.
    """
    for sig in _SIGNALS:
        with contextlib.suppress(ValueError, OSError):
            if signal.getsignal(sig) is _on_sigterm:
                signal.signal(sig, signal.SIG_DFL)


def install_signal_handlers() -> None:
    """Make SIGTERM (and SIGHUP) raise :class:`Terminated` so temporaries are cleaned up.

    Only in this process: forked children (process pools) get the default action back.
    """
    if not _HANDLER_PID:
        os.register_at_fork(after_in_child=_default_signals_in_child)
    _HANDLER_PID[:] = [os.getpid()]
    for sig in _SIGNALS:
        with contextlib.suppress(ValueError, OSError):  # not the main thread
            signal.signal(sig, _on_sigterm)


def finish_file(tmp: Path, path: Path, mode: int | None = None) -> None:
    """Give ``tmp`` its final mode and rename it over ``path``."""
    os.chmod(tmp, file_mode() if mode is None else mode)
    os.replace(tmp, path)
    _TEMPS.pop(tmp, None)


@contextlib.contextmanager
def atomic_file(path: str | Path, *, mode: int | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` if the block succeeds.

    The temporary is removed if the block raises (or SIGTERM arrives). Check the target with
    :func:`check_output_file` first; this function does not refuse existing files.
    """
    target = Path(path)
    try:
        fd, name = tempfile.mkstemp(prefix=f".{target.name[:200]}.", suffix=".tmp",
                                    dir=target.parent)
    except OSError as err:
        raise OutputError(f"{target}: cannot write in {target.parent} ({err.strerror})") from err
    os.close(fd)
    tmp = Path(name)
    register_temp(tmp)
    try:
        yield tmp
        finish_file(tmp, target, mode)
    except OSError as err:
        raise OutputError(f"{target}: writing failed ({err.strerror or err})") from err
    finally:
        discard_temp(tmp)


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; return the path."""
    p = Path(path)
    with atomic_file(p) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return p


read_marker = read_dir_marker
"""The marker of a swaylab output directory, or None (:func:`markers.read_dir_marker`)."""


def foreign_files(directory: Path, marker: dict[str, object], command: str,
                  own: Callable[[Path], bool] | None = None) -> list[str]:
    """What ``directory`` (an earlier ``command`` output with ``marker``) holds that swaylab
    did not write (relative paths, folders once with a slash); ``own`` vouches for
    sub-directories that carry markers of their own.

    Raises:
        OutputError: a marker of an older swaylab that lists no files (nothing can be told).
    """
    known = listed(marker)
    if known is None:
        raise OutputError(f"{directory} was made by an older swaylab {command} that did not list "
                          "the files it wrote; move what you want to keep out of it and remove "
                          "it, or choose another output directory")
    return foreign_entries(directory, known, own=own)


def check_own_files(directory: Path, marker: dict[str, object], command: str) -> None:
    """Refuse ``directory`` when it holds files or folders swaylab did not write, naming them
    (:func:`foreign_files`)."""
    foreign = foreign_files(directory, marker, command)
    if foreign:
        raise OutputError(f"{directory} holds files swaylab {command} did not write "
                          f"({named(foreign)}); move them out of it or choose another output "
                          "directory")


class OutputDir:
    """A directory output built in a temporary sibling and swapped in when complete.

    ``with OutputDir(path, command="estimate", overwrite=False, inputs=[log]) as out:`` checks
    the target (see :meth:`check`), creates ``.NAME.XXXX.tmp/`` beside it and yields it as
    ``out.path``; write every file under ``out.path`` (``out.file("a.csv")`` confines names to
    the directory). On success the marker file is written (the command, its settings and every
    file and folder now in the directory) and the temporary directory replaces ``path`` (an
    earlier output of the same command, holding nothing else, is removed only then); on failure
    the temporary directory is removed and ``path`` is untouched.
    """

    def __init__(self, path: str | Path, *, command: str, overwrite: bool = False,
                 inputs: Iterable[str | Path] = (), settings: dict[str, object] | None = None
                 ) -> None:
        self.target = Path(path)
        self.command = command
        self.overwrite = overwrite
        self.inputs = [Path(p) for p in inputs]
        self.settings = dict(settings or {})
        self._tmp: Path | None = None

    def check(self) -> None:
        """Refuse an input, a file, a directory that no ``command`` run of swaylab made, one that
        holds files swaylab did not write (even with overwrite, naming them), and an earlier
        output without overwrite."""
        p = self.target
        for src in self.inputs:
            if same_file(p, src) or inside(src, p) or (src.is_dir() and inside(p, src)):
                raise OutputError(f"{p}: the output directory would hold or replace an input "
                                  f"({src}); choose another output directory")
        check_parent(p)
        if not p.exists():
            return
        if not p.is_dir() or p.is_symlink():
            raise OutputError(f"{p} exists and is not a directory; choose another output")
        if not any(p.iterdir()):
            return
        marker = read_marker(p)
        if marker is None or marker.get("command") != self.command:
            made = "" if marker is None else f" (made by swaylab {marker.get('command')})"
            raise OutputError(f"{p} is a non-empty directory that swaylab {self.command} did not "
                              f"make{made}; choose another output directory")
        check_own_files(p, marker, self.command)
        if not self.overwrite:
            raise OutputError(f"{p} holds an earlier swaylab {self.command} output; pass "
                              "--overwrite to replace it or choose another output directory")

    @property
    def path(self) -> Path:
        """The temporary directory to write into (valid inside the ``with`` block)."""
        if self._tmp is None:
            raise OutputError(f"{self.target}: OutputDir used outside its with-block")
        return self._tmp

    def file(self, relative: str | Path) -> Path:
        """``relative`` under the temporary directory; refuses names that escape it."""
        rel = Path(relative)
        if rel.is_absolute() or ".." in rel.parts:
            raise OutputError(f"{relative}: output names must stay inside {self.target}")
        out = self.path / rel
        out.parent.mkdir(parents=True, exist_ok=True)
        return out

    def __enter__(self) -> OutputDir:
        self.check()
        try:
            self._tmp = Path(tempfile.mkdtemp(prefix=f".{self.target.name[:200]}.",
                                              suffix=".tmp", dir=self.target.parent))
        except OSError as err:
            raise OutputError(f"{self.target}: cannot write in {self.target.parent} "
                              f"({err.strerror})") from err
        register_temp(self._tmp)
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: object) -> None:
        tmp = self._tmp
        assert tmp is not None
        try:
            if exc_type is None:
                self._commit(tmp)
        finally:
            discard_temp(tmp)
            self._tmp = None

    def _commit(self, tmp: Path) -> None:
        (tmp / MARKER_NAME).write_text(dir_marker_text(self.command, self.settings, tmp),
                                       encoding="utf-8")
        dmode, fmode = dir_mode(), file_mode()
        for root, dirs, files in os.walk(tmp):
            os.chmod(root, dmode)
            for name in files:
                os.chmod(os.path.join(root, name), fmode)
            for name in dirs:
                os.chmod(os.path.join(root, name), dmode)
        target = self.target
        old: Path | None = None
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name[:200]}.", suffix=".old",
                                        dir=target.parent))
            register_temp(old)
            os.rmdir(old)
            os.replace(target, old)
        try:
            os.replace(tmp, target)
        except OSError as err:
            if old is not None:
                os.replace(old, target)
            raise OutputError(f"{target}: cannot move the finished output in place "
                              f"({err.strerror})") from err
        if old is not None:
            discard_temp(old)
