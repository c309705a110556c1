"""Batch building blocks without a cluster: log expansion, hashing, settings, resume identity,
rows read back, and HTML escaping of log-controlled text."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from pipeline.batch.errors import NoLogsError
from pipeline.batch.folder import identity, reusable_row, write_folder
from pipeline.batch.hashing import content_hash
from pipeline.batch.logs import expand_logs, folder_name
from pipeline.batch.pages import render_index, render_log_page
from pipeline.batch.rows import COLUMNS, empty_row, error_row, quality_counts, row_from_json
from pipeline.batch.settings import BatchSettings
from pipeline.statics.springs import Springs

from .conftest import broken_log


def test_globs_keep_logs_and_skip_sidecars(sim_dir: Path) -> None:
    logs = expand_logs([str(sim_dir / "*")])
    assert [log.path.name for log in logs] == ["walk100.bag", "walk_ros2"]  # no .truth.*
    assert all(log.path.is_absolute() for log in logs)
    again = expand_logs([str(sim_dir / "walk_ros2"), str(sim_dir / "*.bag"), str(sim_dir / "*")])
    assert [log.path for log in again] == [log.path for log in logs]  # once each, sorted


def test_glob_matching_nothing_and_missing_path(tmp_path: Path) -> None:
    with pytest.raises(NoLogsError, match="matches nothing"):
        expand_logs([str(tmp_path / "*.mcap")])
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(NoLogsError, match="none is an MCAP"):
        expand_logs([str(tmp_path / "*")])
    with pytest.raises(NoLogsError, match="no such log"):
        expand_logs([str(tmp_path / "absent.mcap")])


def test_folder_names_are_safe_and_unique(tmp_path: Path) -> None:
    assert folder_name(Path("../x/<b>&'.mcap")) == "_b_.mcap"
    assert folder_name(Path("..")) == "log"
    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
        broken_log(tmp_path / sub / "run.mcap")
    logs = expand_logs([str(tmp_path / "*" / "run.mcap")])
    names = [log.folder for log in logs]
    assert len(set(names)) == 2 and all(n.startswith("run.mcap-") for n in names)
    assert names == [log.folder for log in expand_logs([str(tmp_path / "*" / "run.mcap")])]


def test_directory_hash_sees_every_file(sim_dir: Path, tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    shutil.copytree(sim_dir / "walk_ros2", bag)
    before = content_hash(bag)
    assert content_hash(bag) == before
    (bag / "metadata.yaml").write_text((bag / "metadata.yaml").read_text() + "\n")
    assert content_hash(bag) != before


def test_settings_fingerprint_follows_values_not_names() -> None:
    k = Springs.create(6, 30000.0, 30000.0, 40000.0)
    a = BatchSettings(k, "file a.toml", 0.0)
    b = BatchSettings(Springs.create(6, 30000.0, 30000.0, 40000.0), "file b.toml", 0.0)
    assert a.fingerprint() == b.fingerprint()
    assert BatchSettings(k, "x", 10.0).fingerprint() != a.fingerprint()
    assert BatchSettings(None).fingerprint() != a.fingerprint()
    assert "payload" in BatchSettings(k, "x", 10.0).describe_difference(a.to_dict())


def test_ground_and_mounting_in_the_fingerprint_only_when_they_change_the_numbers() -> None:
    """``--ground auto`` without a given mounting is the flat ground earlier batches assumed:
    their fingerprint (and so their resume) is kept; slope, or a mounting, changes it."""
    k = Springs.create(6, 30000.0, 30000.0, 40000.0)
    auto = BatchSettings(k, "file a.toml", 0.0)
    assert "ground" not in auto.values() and "imu_mounting_rotvec_rad" not in auto.values()
    slope = BatchSettings(k, "file a.toml", 0.0, ground="slope")
    mounted = BatchSettings(k, "file a.toml", 0.0, imu_mounting_rotvec_rad=(0.01, 0.0, 0.0))
    assert len({auto.fingerprint(), slope.fingerprint(), mounted.fingerprint()}) == 3
    assert "ground None -> 'slope'" in slope.describe_difference(auto.to_dict())
    assert "IMU mounting" in mounted.describe_difference(auto.to_dict())


def test_quality_counts_sum_per_topic_counters() -> None:
    meta = {"dropped": {"/imu": 2, "/js": 1}, "duplicates": {"/js": 4}, "gaps": [{}, {}],
            "lost": [{}], "salvaged": [], "imu_samples_outside": 3, "warnings": ["a", "b"],
            "nan_samples": {"leg1_hip_yaw": 5}}
    q = quality_counts(meta)
    assert (q["dropped"], q["duplicates"], q["gaps"], q["lost_ranges"], q["nan_samples"],
            q["imu_samples_outside"], q["warnings"]) == (3, 4, 2, 1, 5, 3, 2)


def test_folder_reused_only_for_same_content_settings_and_ok(tmp_path: Path) -> None:
    target = tmp_path / "logs" / "x"
    ident = identity("/data/x.mcap", "abc", "f1")
    row = empty_row("/data/x.mcap", "x", "abc")
    row.update(status="ok", peak_tau_ratio=0.5)
    write_folder(target, ident, row, lambda files: "<html></html>")
    got = reusable_row(target, ident)
    assert got is not None and got["peak_tau_ratio"] == 0.5 and math.isnan(got["duration_s"])
    assert list(got) == list(COLUMNS)
    assert reusable_row(target, identity("/data/x.mcap", "abd", "f1")) is None
    assert reusable_row(target, identity("/data/x.mcap", "abc", "f2")) is None
    err = error_row("/data/x.mcap", "x", "abc", ValueError("bad"))
    write_folder(target, ident, err, lambda files: "<html></html>")
    assert reusable_row(target, ident) is None  # failed logs are always tried again
    (target / "row.json").write_text("{not json")
    assert reusable_row(target, ident) is None


def test_pages_escape_log_controlled_text() -> None:
    evil = "<script>alert('x')</script>"
    row = error_row(f"/logs/{evil}.mcap", "x.mcap", "h", ValueError(f"topic {evil} broken"))
    settings = BatchSettings(None, f"file {evil}.toml").to_dict()
    index = render_index([row], settings)
    error_page = render_log_page(row, settings, warnings=[evil])
    ok = empty_row(f"/logs/{evil}.mcap", "x.mcap", "h")
    ok["status"] = "ok"
    page = render_log_page(ok, settings, warnings=[evil],
                           moves=[{"index": 0, "kind": "lift", "leg": 6, "step": 1,
                                   "t_start": 0.0, "t_end": 1.0, "peak_tau_ratio": 0.5,
                                   "critical_joint": evil, "peak_tau_ratio_measured": None,
                                   "critical_joint_measured": ""}])
    for html in (index, error_page, page):
        assert "<script>" not in html
        assert "&lt;script&gt;" in html
    assert 'href="logs/x.mcap/index.html"' in index
    assert "50.0 %" in page and "lift 6 (step 1)" in page


def test_row_json_has_no_nan(tmp_path: Path) -> None:
    row = error_row("/a.mcap", "a", "h", RuntimeError("boom"), message="internal error: boom")
    write_folder(tmp_path / "a", identity("/a.mcap", "h", "f"), row, lambda files: "")
    data = json.loads((tmp_path / "a" / "row.json").read_text())
    assert data["peak_tau_ratio"] is None and data["status"] == "error"
    assert np.isnan(row_from_json(data)["peak_tau_ratio"])


def test_output_directory_never_holds_or_sits_in_a_log(sim_dir: Path, tmp_path: Path) -> None:
    from pipeline.batch.errors import BatchOutputError
    from pipeline.batch.run import check_output_dir

    logs = expand_logs([str(sim_dir / "*")])
    with pytest.raises(BatchOutputError, match="inside the ROS 2 bag directory"):
        check_output_dir(sim_dir / "walk_ros2" / "out", BatchSettings(), logs)
    with pytest.raises(BatchOutputError, match="lies inside the output directory"):
        check_output_dir(sim_dir, BatchSettings(), logs)
    (tmp_path / "f").write_text("x")
    with pytest.raises(BatchOutputError, match="not a directory"):
        check_output_dir(tmp_path / "f", BatchSettings(), logs)


def test_a_calibration_run_or_a_log_without_progress_is_not_called_a_walk() -> None:
    from pipeline.batch.runkind import run_kind

    n = 50
    pose = np.zeros((n, 7))
    pose[:, 6] = 1.0
    pose[:, 0] = np.linspace(0.0, 0.6, n)  # 0.6 m forward
    valid = np.ones(n, dtype=bool)
    assert run_kind(False, pose, valid, 0.3) == ("walk", "")
    kind, note = run_kind(True, pose, valid, 0.3)
    assert kind == "calibration" and "calibration range readings" in note
    pose[:, 0] = 0.15 * np.sin(np.linspace(0.0, 2 * np.pi, n))  # shifts and back
    kind, note = run_kind(False, pose, valid, 0.3)
    assert kind == "stationary" and "no forward progress" in note
    settings = BatchSettings(None, "default").to_dict()
    row = empty_row("/logs/cal.mcap", "cal.mcap", "h")
    row.update(status="ok", run_kind="calibration", steps=6)
    assert "calibration run, not a walk" in render_index([row], settings)
    page = render_log_page(row, settings, kind_note=run_kind(True, pose, valid, 0.3)[1],
                           sensors_judged=False)
    assert "Not a walk" in page and "Not judged: default springs" in page


def test_a_killed_workers_scratch_is_cleared_and_anything_else_refused(tmp_path: Path) -> None:
    """Ctrl-C can kill a worker mid-log: its hidden scratch folder beside the log folders is
    swaylab's own and is removed on the rerun; a folder of the user's is still refused."""
    from pipeline.batch.errors import BatchOutputError
    from pipeline.batch.folder import work_dir
    from pipeline.batch.run import prepare_output_dir

    out = tmp_path / "out"
    prepare_output_dir(out, BatchSettings(), [])
    scratch = work_dir(out / "logs" / "walk1")
    (scratch / "estimate").mkdir(parents=True)
    (scratch / "estimate" / "part.npy").write_bytes(b"\0" * 8)
    prepare_output_dir(out, BatchSettings(), [])
    assert not scratch.exists()
    (out / "logs" / "mine").mkdir()
    with pytest.raises(BatchOutputError, match=r"logs/mine/"):
        prepare_output_dir(out, BatchSettings(), [])
