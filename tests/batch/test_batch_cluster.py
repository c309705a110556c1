"""``swaylab batch`` end to end on real Dask clusters: a LocalCluster of processes, and a
``dask scheduler`` + ``dask worker`` started as separate processes on loopback.

The rows are checked against what the stages give for the same log run in this process, against
the simulator's truth (sample counts, steps), and across formats (the sample walk as MCAP and as
ROS 1 bag holds the same streams, so its row must not depend on the format).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import cloudpickle
import numpy as np
import pandas as pd
import pytest
from distributed import Client

from pipeline.batch import BatchSettings, expand_logs, run_batch
from pipeline.batch.errors import SettingsMismatchError
from pipeline.batch.rows import QUALITY_COUNTS
from pipeline.batch.run import prepare_output_dir
from pipeline.batch.task import LogJob, process_log
from pipeline.cli.main import main
from pipeline.estimate import estimate_log
from pipeline.fileio.springs_file import read_springs_file, springs_file_text
from pipeline.ingest import TopicMapping, ingest
from pipeline.logio import write_log
from pipeline.robot.model import default_robot
from pipeline.simulate import SimulationConfig, build_plan, simulate, true_springs
from pipeline.statics.springs import Springs

from .conftest import SAMPLES, broken_log


def _sidecar(log: Path) -> tuple[Any, dict[str, Any]]:
    base = log.parent / (log.name.rsplit(".", 1)[0] if log.is_file() else log.name)
    return np.load(f"{base}.truth.npz"), json.loads(Path(f"{base}.truth.json").read_text())


def _truth(log: Path) -> tuple[int, int]:
    """(samples, steps) of a simulated log's truth sidecar."""
    npz, meta = _sidecar(log)
    return int(npz["t"].size), len({m["step"] for m in meta["moves"] if m["step"] > 0})


def _truth_peak(log: Path) -> float:
    """The truth's largest torque ratio over loaded-leg joints during any move."""
    npz, meta = _sidecar(log)
    loaded = np.repeat(npz["in_contact"], 6, axis=1)
    per_sample = np.where(loaded, npz["tau_ratio"], -np.inf).max(axis=1)
    t = npz["t"]
    return max(float(per_sample[(t >= m["t_start"]) & (t <= m["t_end"])].max())
               for m in meta["moves"])


@pytest.fixture
def campaign(tmp_path: Path, sim_dir: Path) -> Path:
    """Logs of several formats and rates, one broken file, all copies (inputs never change)."""
    d = tmp_path / "field"
    d.mkdir()
    for name in ("walk_reference.mcap", "walk_reference_ros1.bag"):
        shutil.copy(SAMPLES / name, d / name)
    shutil.copy(sim_dir / "walk100.bag", d / "walk100.bag")
    shutil.copytree(sim_dir / "walk_ros2", d / "walk_ros2")
    broken_log(d / "broken.mcap")
    return d


def test_local_cluster_rows_resume_and_settings(campaign: Path, tmp_path: Path, sim_dir: Path,
                                                local_client: Client) -> None:
    logs = expand_logs([str(campaign / "*")])
    out = tmp_path / "out"
    settings = BatchSettings()
    seen: list[int] = []
    result = run_batch(logs, out, settings, local_client, progress=lambda d, t: seen.append(d))
    rows = {Path(r["log"]).name: r for r in result.rows}
    assert [Path(r["log"]).name for r in result.rows] == sorted(rows)  # deterministic order
    assert seen[-1] == 5 and result.computed == 5 and result.reused == 0

    bad = rows["broken.mcap"]
    assert bad["status"] == "error" and "broken.mcap" in bad["error"] and bad["error_type"]
    assert (out / "logs" / "broken.mcap" / "index.html").is_file()  # the error has a page
    robot = default_robot()
    for name in ("walk_reference.mcap", "walk100.bag", "walk_ros2"):
        row = rows[name]
        assert row["status"] == "ok", row["error"]
        samples, steps = _truth((SAMPLES if name.startswith("walk_ref") else sim_dir) / name)
        assert row["samples"] == samples and row["steps"] == steps
        tel = ingest(campaign / name)
        est = estimate_log(campaign / name, robot)  # the estimate every command runs
        peak_move = max(est.moves, key=lambda m: m.peak_tau_ratio)
        assert row["peak_tau_ratio"] == pytest.approx(peak_move.peak_tau_ratio, rel=1e-12)
        assert row["peak_joint"] == peak_move.critical_joint
        assert row["peak_move"] == peak_move.index
        meta = tel.metadata.to_dict()
        for key in QUALITY_COUNTS:
            assert row[key] == sum(meta[key].values())
        assert row["gaps"] == len(meta["gaps"])
        assert row["peak_tau_ratio_measured"] == pytest.approx(
            max(m.peak_tau_ratio_measured for m in est.moves), rel=1e-12)
        assert (out / "logs" / row["folder"] / "estimate" / "estimate.json").is_file()
    mcap, bag = rows["walk_reference.mcap"], rows["walk_reference_ros1.bag"]
    for key in ("samples", "steps", "peak_joint", "peak_move_label"):
        assert mcap[key] == bag[key]  # same streams, other container format
    for key in ("peak_tau_ratio", "peak_tau_ratio_measured"):  # (streamed in other batches)
        assert mcap[key] == pytest.approx(bag[key], rel=1e-12)

    table = pd.read_parquet(out / "results.parquet")
    csv = pd.read_csv(out / "results.csv", keep_default_na=False)
    assert list(table["log"]) == [r["log"] for r in result.rows] == list(csv["log"])
    assert np.allclose(table["peak_tau_ratio"].to_numpy(float)[table["status"] == "ok"],
                       [r["peak_tau_ratio"] for r in result.rows if r["status"] == "ok"])
    index = (out / "index.html").read_text()
    worst = max((r for r in result.rows if r["status"] == "ok"),
                key=lambda r: r["peak_tau_ratio"])
    assert f'Highest estimated peak: {100 * worst["peak_tau_ratio"]:.1f} %' in index
    for r in result.rows:
        assert f'href="logs/{r["folder"]}/index.html"' in index

    # rerun: finished logs are reused, the failed one is tried again
    again = run_batch(logs, out, settings, local_client)
    assert (again.computed, again.reused) == (1, 4)
    assert [r["peak_tau_ratio"] for r in again.rows if r["status"] == "ok"] == \
        [r["peak_tau_ratio"] for r in result.rows if r["status"] == "ok"]
    # changed content: only that log is redone, and its row follows the new content
    shutil.copy(SAMPLES / "walk_sway.mcap", campaign / "walk_reference.mcap")
    third = run_batch(logs, out, settings, local_client)
    assert (third.computed, third.reused) == (2, 3)
    new = {Path(r["log"]).name: r for r in third.rows}["walk_reference.mcap"]
    assert new["content_hash"] != mcap["content_hash"]
    assert new["peak_tau_ratio"] != mcap["peak_tau_ratio"]
    # other settings: refused with one clear line, unless --overwrite
    heavier = BatchSettings(None, "default", 100.0)
    with pytest.raises(SettingsMismatchError, match=r"payload 0\.0 -> 100\.0"):
        run_batch(logs, out, heavier, local_client)


def crash_on_crash_logs(job: LogJob) -> dict[str, Any]:
    """Per-log work that kills its worker process for logs named ``crash*``."""
    if Path(job.log).name.startswith("crash"):
        os._exit(17)
    return process_log(job)


def test_worker_dying_mid_batch_is_an_error_row(tmp_path: Path, local_client: Client) -> None:
    d = tmp_path / "logs"
    d.mkdir()
    shutil.copy(SAMPLES / "walk_sway.mcap", d / "good.mcap")
    shutil.copy(SAMPLES / "walk_sway.mcap", d / "crash.mcap")
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        result = run_batch(expand_logs([str(d / "*.mcap")]), tmp_path / "out", BatchSettings(),
                           local_client, work=crash_on_crash_logs)
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    rows = {Path(r["log"]).name: r for r in result.rows}
    assert rows["good.mcap"]["status"] == "ok"
    crash = rows["crash.mcap"]
    assert crash["status"] == "error" and crash["error_type"] == "KilledWorker"
    assert "worker" in crash["error"] and "died" in crash["error"]
    assert list(pd.read_csv(tmp_path / "out" / "results.csv")["status"]) == ["error", "ok"]
    local_client.wait_for_workers(2, timeout=60)  # the nanny brought the worker back


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _dask(*args: str, log: Path) -> subprocess.Popen[bytes]:
    exe = Path(sys.executable).with_name("dask")
    return subprocess.Popen([str(exe), *args], stdout=log.open("wb"), stderr=subprocess.STDOUT,
                            cwd=str(Path(__file__).resolve().parents[2]))


def test_real_scheduler_and_worker_on_loopback(tmp_path: Path, sim_dir: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [_dask("scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard",
                   log=tmp_path / "scheduler.log")]
    try:
        procs.append(_dask("worker", address, "--no-nanny", "--nthreads", "1",
                           "--no-dashboard", "--host", "127.0.0.1",
                           log=tmp_path / "worker.log"))
        out = tmp_path / "out"
        log = sim_dir / "walk100.bag"
        rc = main(["batch", str(log), "-o", str(out), "--scheduler", address, "--workers", "1",
                   "--connect-timeout", "60", "--calibration",
                   str(SAMPLES / "calibration.mcap")])
        assert rc == 0, capsys.readouterr().err
        table = pd.read_parquet(out / "results.parquet")
        assert list(table["status"]) == ["ok"] and list(table["log"]) == [str(log)]
        assert list(table["samples"]) == [_truth(log)[0]]
        assert "1 logs: 1 ok, 0 error" in capsys.readouterr().out
        # with springs calibrated from the calibration run, the peak is the truth's
        assert table["peak_tau_ratio"][0] == pytest.approx(_truth_peak(log), abs=0.02)
        # --calibration fitted the springs once, near the simulator's truth, and the worker
        # estimated with exactly those
        truth = json.loads((SAMPLES / "calibration.truth.json").read_text())["springs"]["k_zz"]
        fitted = json.loads((out / ".swaylab-output.json").read_text())["settings"]["springs"]
        np.testing.assert_allclose(fitted["k_zz"], truth, rtol=0.02)
        used = json.loads((out / "logs" / "walk100.bag" / "estimate" / "estimate.json")
                          .read_text())["springs"]
        assert used["k_zz"] == pytest.approx(fitted["k_zz"], rel=1e-12)
        assert "calibration" in (out / "index.html").read_text()
        rc = main(["batch", str(log), "-o", str(out), "--scheduler", address,
                   "--calibration", str(SAMPLES / "calibration.mcap")])
        assert rc == 0 and "(0 processed, 1 reused" in capsys.readouterr().out
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)


def test_cli_bad_inputs_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                     ) -> None:
    assert main(["batch", str(tmp_path / "*.mcap"), "-o", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "matches nothing" in err
    port = _free_port()
    start = time.monotonic()
    rc = main(["batch", str(SAMPLES / "walk_sway.mcap"), "-o", str(tmp_path / "o"),
               "--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout", "2"])
    assert rc == 1 and time.monotonic() - start < 10
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no Dask scheduler answered" in err
    assert not (tmp_path / "o").exists()
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("precious")
    assert main(["batch", str(SAMPLES / "walk_sway.mcap"), "-o", str(foreign)]) == 1
    assert "did not make" in capsys.readouterr().err
    assert (foreign / "thesis.tex").read_text() == "precious"
    assert main(["batch", str(SAMPLES / "walk_sway.mcap"), "-o", str(tmp_path / "o"),
                 "--scheduler", "localhost:8786"]) == 2
    capsys.readouterr()
    earlier = tmp_path / "earlier"
    prepare_output_dir(earlier, BatchSettings(None, "default", 100.0), [])
    assert main(["batch", str(SAMPLES / "walk_sway.mcap"), "-o", str(earlier)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "other settings (payload 100.0 -> 0.0)" in err


EXTERNAL = Path(__file__).resolve().parents[3] / "shared" / "external_logs"


@pytest.mark.skipif(not EXTERNAL.is_dir(), reason="no ../shared/external_logs beside the project")
def test_third_party_logs_are_error_rows_naming_the_file(tmp_path: Path,
                                                         local_client: Client) -> None:
    """None of them is a walking robot's log: each is one clear error row, none an internal
    error, and the batch completes with every row and page."""
    logs = expand_logs([str(EXTERNAL / "mcap_crate" / "*.mcap"), str(EXTERNAL / "rosbag2" / "*")])
    result = run_batch(logs, tmp_path / "out", BatchSettings(), local_client)
    assert len(result.rows) == len(logs) >= 8
    for row in result.rows:
        assert row["status"] == "error"
        assert Path(row["log"]).name in row["error"] and "internal error" not in row["error"]
        assert (tmp_path / "out" / "logs" / row["folder"] / "index.html").is_file()


def test_topic_mapping_and_springs_reach_the_workers(tmp_path: Path,
                                                     local_client: Client) -> None:
    """A log whose joint states and IMU are on other topics: read with the default mapping
    (each the log's only topic of its type, said in its warnings); the mapping reaches the
    workers (no IMU read when it says so), and so do the springs file's values."""
    robot = default_robot()
    sim = simulate(robot, build_plan(robot, "reference", n_steps=1),
                   true_springs(6, np.random.default_rng(4)), SimulationConfig(seed=4))
    d = tmp_path / "logs"
    d.mkdir()
    write_log(sim.streams, d / "renamed.mcap", "mcap",
              topics={"joint_states": "/athlete/joints", "imu": "/athlete/imu"})
    logs = expand_logs([str(d / "renamed.mcap")])
    plain = run_batch(logs, tmp_path / "plain", BatchSettings(), local_client)
    assert plain.rows[0]["status"] == "ok", plain.rows[0]["error"]
    est = json.loads((tmp_path / "plain" / "logs" / plain.rows[0]["folder"] / "estimate" /
                      "estimate.json").read_text())
    assert est["attitude_source"] == "kinematics+imu"
    assert any("/athlete/imu (sensor_msgs/Imu): used as the IMU" in w
               for w in est["ingest"]["warnings"])
    mapping = TopicMapping(joint_states="/athlete/joints", imu="")
    k_zz = [30000.0, 32000.0, 34000.0, 36000.0, 38000.0, 40000.0]
    springs = tmp_path / "springs.toml"
    springs.write_text(springs_file_text(Springs.create(6, 25000.0, 25000.0, np.array(k_zz))))
    mapped = BatchSettings(read_springs_file(springs, 6).springs, "file", mapping=mapping)
    assert mapped.fingerprint() != BatchSettings(mapped.springs).fingerprint()
    ok = run_batch(logs, tmp_path / "mapped", mapped, local_client)
    row = ok.rows[0]
    assert row["status"] == "ok", row["error"]
    assert row["samples"] == sim.truth.t.size and row["steps"] == 1
    used = json.loads((tmp_path / "mapped" / "logs" / row["folder"] / "estimate" /
                       "estimate.json").read_text())["springs"]
    assert used["k_zz"] == k_zz and used["k_xx"] == [25000.0] * 6  # the file's, on the worker
    assert json.loads((tmp_path / "mapped" / "logs" / row["folder"] / "estimate" /
                       "estimate.json").read_text())["attitude_source"] == "kinematics only"


def test_interrupted_batch_leaves_no_tables_and_resumes(tmp_path: Path, sim_dir: Path,
                                                        local_client: Client) -> None:
    """Ctrl-C in the middle of `swaylab batch`: exit 130, finished logs' folders kept, no
    results table (a partial batch is never presented as complete); the rerun reuses them."""
    d = tmp_path / "logs"
    d.mkdir()
    n = 5
    for k in range(n):
        shutil.copytree(sim_dir / "walk_ros2", d / f"walk{k}")
    out = tmp_path / "out"
    # Ctrl-C as in a terminal, even if this test runs where SIGINT is ignored (a background
    # job inherits SIG_IGN, and Python then installs no KeyboardInterrupt handler)
    code = ("import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
            "from pipeline.cli.main import main; raise SystemExit(main(sys.argv[1:]))")
    proc = subprocess.Popen([sys.executable, "-c", code, "batch",
                             str(d / "walk*"), "-o", str(out), "--workers", "1"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while not list(out.glob("logs/*/row.json")) and time.monotonic() < deadline:
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 130
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    done = len(list(out.glob("logs/*/row.json")))
    assert 1 <= done < n
    assert not (out / "results.csv").exists() and not (out / "results.parquet").exists()
    result = run_batch(expand_logs([str(d / "walk*")]), out, BatchSettings(), local_client)
    assert result.reused == done and result.computed == n - done
    assert [r["status"] for r in result.rows] == ["ok"] * n
