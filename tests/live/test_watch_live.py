"""``swaylab watch`` as a process beside a writer process that records a walk in real time.

The writer (:mod:`tests.live.replay`) appends the simulated walk's messages at their log
times with the ``mcap`` Writer, finishing a chunk every 0.2 s as a recorder does, and logs
when it handed each joint-state sample to the writer. The latency of an alarm is its
``emitted_unix_s`` minus that time (the chunk's buffering included). Also here: Ctrl-C, and
the alarms against the whole-log estimate.
"""

from __future__ import annotations

import itertools
import json
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from pipeline.estimate.files import read_estimate
from pipeline.ingest import ingest
from pipeline.robot.model import default_robot
from tests.live._procs import PAYLOAD_KG, Run, replay, watcher

KEYS = {"t", "level", "joint", "ratio", "emitted_unix_s"}
LATENCY_TARGET_S = 1.0


def _started(proc: object, what: str = "watching") -> None:
    """Wait until the watcher's first stderr line (it is set up), plus its warm-up."""
    line = proc.stderr.readline().decode()  # type: ignore[attr-defined]
    assert what in line, line
    time.sleep(1.0)


def _times(path: Path) -> dict[int, dict[str, float]]:
    return {d["stamp_ns"]: d for d in map(json.loads, path.read_text().splitlines())}


@pytest.fixture(scope="module")
def live_run(walk: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """The walk recorded in real time (9 s) and watched; the watcher's lines and outputs."""
    d = tmp_path_factory.mktemp("live")
    log, times, go, out = d / "live.mcap", d / "times.jsonl", d / "go", d / "out"
    writer = replay(walk, log, times, "--flush-s", "0.2", "--wait-for", str(go))
    while not log.exists():
        time.sleep(0.02)
    proc = watcher(log, "--jsonl", "--payload", PAYLOAD_KG, "--idle-s", "5", "-o", out)
    _started(proc)
    go.touch()
    stdout, stderr = proc.communicate(timeout=90)
    writer.wait(timeout=30)
    return {"rc": proc.returncode, "lines": stdout.decode().splitlines(),
            "err": stderr.decode().splitlines(), "times": _times(times), "out": out,
            "log": log}


def _late(err: list[str]) -> set[tuple[str, str, str]]:
    """(stamp text, level, joint) of the alarms stderr marks late."""
    out = set()
    for line in err:
        if "(late:" in line:
            level = line.split(": ", 1)[1].split(" ", 1)[0].lower()
            stamp = line.split("(stamp ", 1)[1].split(")", 1)[0]
            joint = line.split("): ", 1)[1].split(" ", 1)[0]
            out.add((stamp, level, joint))
    return out


def test_alarm_latency_within_a_second(live_run: dict[str, object]) -> None:
    """From the writer handing a sample over to its alarm on stdout: at most 1 s. Alarms
    the revision finds (a plant's start, seen once the foot is down) are reported beside."""
    assert live_run["rc"] == 0, live_run["err"]
    times: dict[int, dict[str, float]] = live_run["times"]  # type: ignore[assignment]
    late = _late(live_run["err"])  # type: ignore[arg-type]
    stamps = np.array(sorted(times))
    lat: dict[bool, list[float]] = {False: [], True: []}
    lat_flush = []
    for d in map(json.loads, live_run["lines"]):  # type: ignore[arg-type]
        if d["level"] == "status":
            continue
        k = int(stamps[np.argmin(np.abs(stamps - d["t"] * 1e9))])
        assert abs(k - d["t"] * 1e9) < 1e3  # the alarm's t is a sample's header stamp
        is_late = (f"{d['t']:.3f}", d["level"], d["joint"]) in late
        lat[is_late].append(d["emitted_unix_s"] - times[k]["added_unix_s"])
        lat_flush.append(d["emitted_unix_s"] - times[k]["flushed_unix_s"])
    on_time = np.array(lat[False])
    assert on_time.size >= 2
    print(f"alarm latency from the write: p50 {np.median(on_time):.3f} s, max "
          f"{on_time.max():.3f} s over {on_time.size} alarms (from the chunk's flush: p50 "
          f"{np.median(lat_flush):.3f} s); {len(lat[True])} late alarms: "
          + (f"p50 {np.median(lat[True]):.3f} s, max {np.max(lat[True]):.3f} s"
             if lat[True] else "none"))
    assert min(lat_flush) > 0
    assert on_time.max() <= LATENCY_TARGET_S


def test_json_lines_schema_and_status_rate(live_run: dict[str, object]) -> None:
    rows = [json.loads(line) for line in live_run["lines"]]  # type: ignore[attr-defined]
    assert rows and all(set(r) == KEYS for r in rows)
    assert {r["level"] for r in rows} == {"warn", "fail", "status"}
    names = set(default_robot().joint_names)
    for r in rows:
        assert isinstance(r["t"], float) and isinstance(r["emitted_unix_s"], float)
        assert r["joint"] is None or r["joint"] in names
        assert r["ratio"] is None or isinstance(r["ratio"], float)
    status = [r for r in rows if r["level"] == "status"]
    span = status[-1]["emitted_unix_s"] - status[0]["emitted_unix_s"]
    assert len(status) == pytest.approx(span + 1, abs=3)  # about one a second
    assert all(b["emitted_unix_s"] >= a["emitted_unix_s"] for a, b in itertools.pairwise(rows))


def test_alarms_agree_with_the_whole_log_estimate(live_run: dict[str, object],
                                                  walk: Path, run: Run) -> None:
    """Every alarm is a joint the final estimate has over the level there (within the
    smoother's edge effect), and every joint that the final estimate takes clearly over 90 %
    on a loaded leg warned; the -o outputs equal ``swaylab estimate`` of the closed log."""
    out: Path = live_run["out"]  # type: ignore[assignment]
    est = read_estimate(out)
    rc, _, err = run("estimate", live_run["log"], "-o", out.parent / "ref", "--payload",
                     PAYLOAD_KG)
    assert rc == 0, err
    ref = read_estimate(out.parent / "ref")
    for name in ("t", "tau_ratio", "max_tau_ratio", "forces", "base_pose", "tau_measured"):
        np.testing.assert_allclose(getattr(est, name), getattr(ref, name), rtol=0, atol=1e-9,
                                   equal_nan=True)
    robot = default_robot()
    loaded = est.in_contact[:, robot.leg_of_joint] & est.valid[:, None]
    final = np.where(loaded, est.tau_ratio, np.nan)
    alarms = [json.loads(s) for s in live_run["lines"]]  # type: ignore[attr-defined]
    alarms = [a for a in alarms if a["level"] != "status"]
    for a in alarms:
        i = int(np.argmin(np.abs(est.t - a["t"])))
        j = robot.joint_names.index(a["joint"])
        assert abs(final[i, j] - a["ratio"]) < 0.05, a
    warned = {a["joint"] for a in alarms if a["level"] == "warn"}
    over = {robot.joint_names[j] for j in np.flatnonzero(np.nanmax(
        np.where(np.isnan(final), -1, final), axis=0) >= 0.95)}
    assert over and over <= warned


def test_ctrl_c_ends_with_outputs_up_to_the_last_sample(walk: Path, tmp_path: Path,
                                                        run: Run) -> None:
    """SIGINT mid-recording: exit 130, and the outputs are ``swaylab estimate`` of exactly
    the bytes read (the cut the ingest reports), a prefix of the walk's samples."""
    log, times, go, out = (tmp_path / "live.mcap", tmp_path / "times.jsonl", tmp_path / "go",
                           tmp_path / "out")
    writer = replay(walk, log, times, "--speed", "2", "--wait-for", str(go))
    while not log.exists():
        time.sleep(0.02)
    proc = watcher(log, "--payload", PAYLOAD_KG, "-o", out)
    _started(proc)
    go.touch()
    time.sleep(2.5)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    writer.wait(timeout=30)
    assert proc.returncode == 130, stderr.decode()
    assert "interrupted" in stderr.decode()
    est = read_estimate(out)
    cut = {r["reason"] for r in est.ingest["salvaged"] if "cut at byte" in r["reason"]}
    assert len(cut) == 1
    at = int(cut.pop().rsplit(" ", 1)[1])
    prefix = tmp_path / "prefix.mcap"
    prefix.write_bytes(log.read_bytes()[:at])
    rc, _, err = run("estimate", prefix, "-o", tmp_path / "ref", "--payload", PAYLOAD_KG)
    assert rc == 0, err
    ref = read_estimate(tmp_path / "ref")
    assert 100 < len(est.t) < len(ingest(walk).t)
    np.testing.assert_array_equal(est.t, ingest(walk).t[:len(est.t)])
    for name in ("t", "tau_ratio", "forces", "in_contact"):
        np.testing.assert_allclose(getattr(est, name), getattr(ref, name), rtol=0, atol=1e-9,
                                   equal_nan=True)
    assert est.ingest["source"] == str(log)
