"""Nothing the user owns is lost: an overwrite flag replaces only a previous output of the same
kind, never a directory tree, a file the command did not make, or an input; every file a
command writes (sidecars too) is checked before any work starts."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from tests.cli.conftest import Run, listing


def _tree(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_simulate_force_never_replaces_a_directory_of_other_files(tmp_path: Path,
                                                                  run: Run) -> None:
    out = tmp_path / "DIR"
    out.mkdir()
    (out / "thesis.tex").write_text("years of work")
    (out / "sub").mkdir()
    (out / "sub" / "data.csv").write_text("1,2,3")
    before = _tree(out)
    for argv in (["--force"], ["--overwrite"], ["--format", "ros2", "--force"],
                 ["--format", "ros2-mcap", "--overwrite"]):
        rc, lines = run("simulate", "--steps", "1", "-o", out, *argv)
        assert rc == 1 and len(lines) == 1, (argv, lines)
        assert "DIR" in lines[0] and "choose another output" in lines[0]
        assert _tree(out) == before
    assert listing(tmp_path) == ["DIR"]


def test_simulate_force_never_replaces_a_bag_it_did_not_write(tmp_path: Path, run: Run,
                                                              log: Path) -> None:
    """A ROS 2 bag directory recorded elsewhere (no truth sidecar naming it) stays."""
    from pipeline.logio import write_log
    from pipeline.logio.synthetic import synthetic_streams

    bag = write_log(synthetic_streams(duration_s=0.5), tmp_path / "field_bag", "ros2")
    before = _tree(bag)
    rc, lines = run("simulate", "--steps", "1", "--format", "ros2", "-o", bag, "--force")
    assert rc == 1 and "swaylab simulate did not write" in lines[0]
    assert _tree(bag) == before


def test_simulate_force_never_replaces_a_file_of_another_kind(tmp_path: Path,
                                                              run: Run) -> None:
    out = tmp_path / "walk.mcap"
    out.write_text("my notes, not an MCAP log")
    rc, lines = run("simulate", "--steps", "1", "-o", out, "--force")
    assert rc == 1 and "is not an earlier swaylab mcap output" in lines[0]
    assert out.read_text() == "my notes, not an MCAP log"
    assert listing(tmp_path) == ["walk.mcap"]


def test_ingest_never_replaces_its_input(tmp_path: Path, run: Run, log: Path) -> None:
    """The log's format is its content: an MCAP named .parquet, given as its own output."""
    disguised = tmp_path / "log.parquet"
    shutil.copy(log, disguised)
    before = disguised.read_bytes()
    rc, lines = run("ingest", disguised, "-o", disguised, "--overwrite")
    assert rc == 1 and len(lines) == 1 and "is an input" in lines[0]
    assert disguised.read_bytes() == before
    link = tmp_path / "alias.parquet"
    link.symlink_to(disguised)
    rc, lines = run("ingest", disguised, "-o", link, "--overwrite")
    assert rc == 1 and "is an input" in lines[0]
    assert disguised.read_bytes() == before


def test_ingest_never_writes_into_a_bag_directory_it_reads(tmp_path: Path, run: Run) -> None:
    from pipeline.logio import write_log
    from pipeline.logio.synthetic import synthetic_streams

    bag = write_log(synthetic_streams(duration_s=0.5), tmp_path / "bag", "ros2")
    before = _tree(bag)
    rc, lines = run("ingest", bag, "-o", bag / "out.parquet")
    assert rc == 1 and "is an input" in lines[0]
    assert _tree(bag) == before


def test_ingest_checks_the_csv_sidecar_before_any_work(tmp_path: Path, run: Run,
                                                       log: Path) -> None:
    side = tmp_path / "side.csv.meta.json"
    side.write_text('{"mine": true}')
    rc, lines = run("ingest", log, "-o", tmp_path / "side.csv")
    assert rc == 1 and len(lines) == 1
    assert "side.csv.meta.json exists" in lines[0]
    assert side.read_text() == '{"mine": true}'
    assert listing(tmp_path) == ["side.csv.meta.json", "walk.mcap"]
    rc, lines = run("ingest", log, "-o", tmp_path / "side.csv", "--overwrite")
    assert rc == 1 and "is not an earlier swaylab telemetry output" in lines[0]
    assert side.read_text() == '{"mine": true}'
    assert listing(tmp_path) == ["side.csv.meta.json", "walk.mcap"]


def test_ingest_overwrite_replaces_its_own_previous_csv_and_sidecar(tmp_path: Path, run: Run,
                                                                    log: Path) -> None:
    """The sidecar names the CSV it describes (size, modification time): an earlier CSV is
    replaced, the same CSV once edited by hand is the user's and stays."""
    out = tmp_path / "t.csv"
    assert run("ingest", log, "-o", out)[0] == 0
    side = tmp_path / "t.csv.meta.json"
    meta = json.loads(side.read_text())
    assert set(meta) == {"metadata", "ranges", "swaylab_output", "table"}
    assert meta["table"]["name"] == "t.csv" and meta["table"]["bytes"] == out.stat().st_size
    assert run("ingest", log, "-o", out, "--overwrite")[0] == 0
    assert out.read_text().startswith("t,stamp_ns,q.leg1_hip_yaw")  # no comment line
    assert listing(tmp_path) == ["t.csv", "t.csv.meta.json", "walk.mcap"]
    out.write_text("t,stamp_ns,my own column\n")
    rc, lines = run("ingest", log, "-o", out, "--overwrite")
    assert rc == 1 and len(lines) == 1 and "t.csv exists and is not an earlier swaylab" in lines[0]
    assert out.read_text() == "t,stamp_ns,my own column\n"


def test_ingest_overwrite_never_replaces_a_directory(tmp_path: Path, run: Run,
                                                     log: Path) -> None:
    out = tmp_path / "results.parquet"
    out.mkdir()
    (out / "part-0.parquet").write_bytes(b"PAR1...")
    rc, lines = run("ingest", log, "-o", out, "--overwrite")
    assert rc == 1 and "is a directory" in lines[0]
    assert (out / "part-0.parquet").read_bytes() == b"PAR1..."
