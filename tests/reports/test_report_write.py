"""The report directory written by two processes (the figures' files by a forked one, the HTML
and PDF here) holds the same files, byte for byte, as one process writes; a failure in the
forked process reaches the caller as its own error."""

from __future__ import annotations

import multiprocessing
from pathlib import Path

import pytest

from reports.write import write_report_dir
from tests.reports._docs import make_doc


def _report_children() -> list[multiprocessing.process.BaseProcess]:
    """The report's forked processes still alive (other tests of the same worker may have
    left processes of their own, e.g. a Dask cluster's workers)."""
    return [p for p in multiprocessing.active_children() if p.name == "swaylab-report-files"]


def test_two_processes_write_the_files_one_writes(tmp_path: Path) -> None:
    one, two = tmp_path / "one", tmp_path / "two"
    one.mkdir()
    two.mkdir()
    paths_one = write_report_dir(make_doc(), one, springs_text="# springs\n", processes=1)
    paths_two = write_report_dir(make_doc(), two, springs_text="# springs\n", processes=2)
    rel_one = sorted(str(p.relative_to(one)) for p in paths_one)
    rel_two = sorted(str(p.relative_to(two)) for p in paths_two)
    assert rel_one == rel_two and len(set(rel_two)) == len(rel_two)
    on_disk = sorted(str(p.relative_to(two)) for p in two.rglob("*") if p.is_file())
    assert on_disk == rel_two  # every file written is listed, nothing else is there
    assert {"results.json", "report.html", "report.pdf", "springs.toml", "steps.csv",
            "figures/steps_reference.svg", "figures/steps_reference.png"} <= set(rel_two)
    for rel in rel_one:
        assert (one / rel).read_bytes() == (two / rel).read_bytes(), rel
    assert not _report_children()  # the forked process was reaped


def test_a_failure_of_the_forked_process_is_the_callers_error(tmp_path: Path) -> None:
    (tmp_path / "figures").write_text("a file where the figures' folder goes")
    with pytest.raises(FileExistsError, match="figures"):
        write_report_dir(make_doc(), tmp_path, processes=2)
    assert not _report_children()
    assert not (tmp_path / "report.pdf").exists()
