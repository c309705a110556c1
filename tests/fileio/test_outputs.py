"""The output policy: checks before work, atomic files and directories, modes, SIGTERM cleanup."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from pipeline.errors import OutputError
from pipeline.fileio.markers import parquet_marker
from pipeline.fileio.outputs import (
    MARKER_NAME,
    OutputDir,
    atomic_file,
    check_output_file,
    write_text_atomic,
)


def test_existing_file_needs_overwrite_and_the_same_marker(tmp_path: Path) -> None:
    """A valid Parquet file is not an earlier output; one carrying the marker of the same
    output is, one carrying another output's marker is not."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({"a": [1.0, 2.0]})
    mine = tmp_path / "mine.parquet"
    pq.write_table(table, mine)
    ours = tmp_path / "t.parquet"
    pq.write_table(table.replace_schema_metadata(parquet_marker("telemetry")), ours)
    with pytest.raises(OutputError, match="exists; pass --overwrite"):
        check_output_file(ours, what="telemetry")
    assert check_output_file(ours, what="telemetry", overwrite=True) == ours
    for path, what in ((mine, "telemetry"), (ours, "results")):
        with pytest.raises(OutputError, match="not an earlier swaylab"):
            check_output_file(path, what=what, overwrite=True)
    notes = tmp_path / "notes.parquet"
    notes.write_text("my notes, not a table")
    with pytest.raises(OutputError, match="not an earlier swaylab telemetry output"):
        check_output_file(notes, what="telemetry", overwrite=True)
    with pytest.raises(OutputError, match="is a directory"):
        check_output_file(tmp_path, kind="csv", overwrite=True)


def test_input_parent_and_name_checks(tmp_path: Path) -> None:
    log = tmp_path / "walk.mcap"
    log.write_bytes(b"\x89MCAP0\r\n")
    with pytest.raises(OutputError, match="is an input"):
        check_output_file(log, overwrite=True, inputs=[log])
    with pytest.raises(OutputError, match="is an input"):
        check_output_file(tmp_path / "." / "walk.mcap", overwrite=True, inputs=[log])
    with pytest.raises(OutputError, match="is a file, not a directory"):
        check_output_file(log / "x.csv")
    with pytest.raises(OutputError, match="does not exist"):
        check_output_file(tmp_path / "nope" / "x.csv")
    with pytest.raises(OutputError, match="too long"):
        check_output_file(tmp_path / ("x" * 300 + ".csv"))


def test_atomic_file_mode_and_failure(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        out = write_text_atomic(tmp_path / "a.json", "{}")
        assert out.stat().st_mode & 0o777 == 0o644
        os.umask(0o077)
        write_text_atomic(tmp_path / "b.json", "{}")
        assert (tmp_path / "b.json").stat().st_mode & 0o777 == 0o600
    finally:
        os.umask(old)
    target = tmp_path / "c.csv"
    with pytest.raises(RuntimeError), atomic_file(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert not target.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "b.json"]


def test_output_dir_refuses_foreign_dirs_and_swaps_in(tmp_path: Path) -> None:
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("precious")
    for overwrite in (False, True):
        with pytest.raises(OutputError, match="did not make"), \
                OutputDir(foreign, command="estimate", overwrite=overwrite):
            pass
    assert (foreign / "thesis.tex").read_text() == "precious"

    out = tmp_path / "est"
    with OutputDir(out, command="estimate") as od:
        od.file("moves.csv").write_text("a\n")
        assert not out.exists()  # nothing presented before it is complete
    assert (out / "moves.csv").read_text() == "a\n"
    assert (out / MARKER_NAME).is_file()
    with pytest.raises(OutputError, match="pass --overwrite"), \
            OutputDir(out, command="estimate"):
        pass
    with pytest.raises(OutputError, match="made by swaylab estimate"), \
            OutputDir(out, command="run", overwrite=True):
        pass
    with pytest.raises(ValueError), OutputDir(out, command="estimate", overwrite=True) as od:
        od.file("moves.csv").write_text("new\n")
        raise ValueError("stage failed")
    assert (out / "moves.csv").read_text() == "a\n"  # the earlier result survives a failure
    with OutputDir(out, command="estimate", overwrite=True) as od:
        od.file("other.csv").write_text("b\n")
        with pytest.raises(OutputError, match="inside"):
            od.file("../escape.csv")
    assert sorted(p.name for p in out.iterdir()) == sorted([MARKER_NAME, "other.csv"])
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
    with pytest.raises(OutputError, match="input"), \
            OutputDir(tmp_path, command="estimate", inputs=[tmp_path / "mine" / "thesis.tex"]):
        pass


def test_sigterm_removes_temporaries(tmp_path: Path) -> None:
    script = textwrap.dedent(f"""
        import sys, time
        from pathlib import Path
        from pipeline.fileio.outputs import OutputDir, atomic_file, install_signal_handlers
        install_signal_handlers()
        with OutputDir(Path({str(tmp_path / 'out')!r}), command="x") as od, \\
                atomic_file(Path({str(tmp_path / 'f.csv')!r})) as tmp:
            tmp.write_text("partial")
            od.file("a.txt").write_text("partial")
            print("ready", flush=True)
            time.sleep(30)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                            cwd=Path(__file__).resolve().parents[2])
    assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=20)
    assert proc.returncode != 0
    assert list(tmp_path.iterdir()) == []


def test_forked_workers_die_quietly_and_leave_the_parents_temporaries(tmp_path: Path) -> None:
    script = textwrap.dedent(f"""
        import multiprocessing as mp, time
        from pathlib import Path
        from pipeline.fileio.outputs import atomic_file, install_signal_handlers
        install_signal_handlers()
        with atomic_file(Path({str(tmp_path / 'f.csv')!r})) as tmp:
            tmp.write_text("half")
            pool = mp.get_context("fork").Pool(2)
            pool.map(abs, [1, 2, 3])
            import signal
            child = pool.apply(signal.getsignal, (signal.SIGTERM,))
            assert child == signal.SIG_DFL, child  # a blocked worker must die on SIGTERM
            pool.terminate()  # SIGTERM to the workers, which inherited the handler
            pool.join()
            assert tmp.exists(), "a worker removed the parent's temporary"
            tmp.write_text("whole")
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          cwd=Path(__file__).resolve().parents[2], timeout=60, check=False)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    assert (tmp_path / "f.csv").read_text() == "whole"
