"""``swaylab watch`` on the cases of a field test: a recording that stops, a record cut at the
end of the file, a recorder that starts a new file, a ROS 2 bag growing, and bad input (a
log that never grows, a file replaced under the watcher, a log of another robot)."""

from __future__ import annotations

import json
import os
import shutil
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import Writer

from pipeline.estimate.files import read_estimate
from pipeline.ingest import ingest
from pipeline.robot.model import default_robot
from tests.cli._renamed import SITE_NAMES, rewrite_mcap
from tests.live._procs import PAYLOAD_KG, Run, replay

ARRAYS = ("t", "q", "base_pose", "forces", "in_contact", "tau", "tau_ratio", "max_tau_ratio",
          "tau_measured", "valid")


def _same_estimate(a: Path, b: Path) -> None:
    ea, eb = read_estimate(a), read_estimate(b)
    for name in ARRAYS:
        np.testing.assert_allclose(np.asarray(getattr(ea, name), float),
                                   np.asarray(getattr(eb, name), float), rtol=0, atol=1e-9,
                                   equal_nan=True, err_msg=name)
    assert [m.kind for m in ea.moves] == [m.kind for m in eb.moves]


def _later(delay_s: float, fn: object) -> threading.Thread:
    th = threading.Thread(target=lambda: (time.sleep(delay_s), fn()))  # type: ignore[operator]
    th.start()
    return th


def test_idle_end_writes_the_estimate_of_everything_read(walk: Path, tmp_path: Path,
                                                         run: Run) -> None:
    """A recorder that stops without closing the file: the watcher ends after --idle-s and
    its -o outputs equal ``swaylab estimate`` of the file as the recorder left it."""
    log = tmp_path / "live.mcap"
    writer = replay(walk, log, tmp_path / "times.jsonl", "--speed", "20", "--no-finish")
    while not log.exists():
        time.sleep(0.02)
    rc, _, err = run("watch", log, "--payload", PAYLOAD_KG, "--idle-s", "1.5", "-o",
                     tmp_path / "out")
    writer.wait(timeout=30)
    assert rc == 0, err
    assert any("did not grow for 1.5 s: the recording stopped" in e for e in err)
    assert any(f"{len(ingest(walk).t)} samples read" in e for e in err)
    rc, _, err = run("estimate", log, "-o", tmp_path / "ref", "--payload", PAYLOAD_KG)
    assert rc == 0, err
    _same_estimate(tmp_path / "out", tmp_path / "ref")


def test_record_cut_at_the_end_is_waited_for(walk: Path, tmp_path: Path, run: Run) -> None:
    """Half of a chunk record on disk for 1 s: no error; once the rest is written the
    watcher reads every sample and ends at the footer."""
    data = walk.read_bytes()
    log = tmp_path / "live.mcap"
    cut = len(data) // 2
    log.write_bytes(data[:cut])

    def finish() -> None:
        with log.open("ab") as fh:
            fh.write(data[cut:])

    th = _later(1.0, finish)
    rc, _, err = run("watch", log, "--payload", PAYLOAD_KG, "--idle-s", "5")
    th.join()
    assert rc == 0, err
    assert any("closed by the recorder" in e for e in err)
    assert any(f"{len(ingest(walk).t)} samples read" in e for e in err)


def test_follow_dir_switches_to_the_new_file(walk: Path, tmp_path: Path, run: Run) -> None:
    rec = tmp_path / "rec"
    rec.mkdir()
    old = rec / "old.mcap"
    shutil.copy(walk, old)
    os.utime(old, (time.time() - 60, time.time() - 60))
    new = rec / "new.mcap"
    writer = replay(walk, new, tmp_path / "times.jsonl", "--speed", "20")
    rc, _, err = run("watch", rec, "--follow-dir", "--payload", PAYLOAD_KG, "--idle-s", "3",
                     "-o", tmp_path / "out")
    writer.wait(timeout=30)
    assert rc == 0, err
    assert any(f"following {old}" in e for e in err)
    assert any(f"the recorder started a new log, {new}; following it" in e for e in err)
    t = ingest(walk).t
    for name in ("old", "new"):
        np.testing.assert_array_equal(read_estimate(tmp_path / "out" / name).t, t)


def test_ros2_bag_directory_growing(walk_bag: Path, tmp_path: Path, run: Run) -> None:
    """The storage .mcap of a bag directory written as ros2 bag record does (ROS 2 CDR
    messages, the mcap writer; no metadata.yaml until the end): followed and estimated."""
    storage = sorted(walk_bag.glob("*.mcap"))
    assert len(storage) == 1
    bag = tmp_path / "bag"
    bag.mkdir()
    writer = replay(storage[0], bag / "bag_0.mcap", tmp_path / "times.jsonl", "--speed", "20")
    rc, _, err = run("watch", bag, "--payload", PAYLOAD_KG, "--idle-s", "3", "-o",
                     tmp_path / "out")
    writer.wait(timeout=30)
    assert rc == 0, err
    assert any("closed by the recorder" in e for e in err)
    rc, _, err = run("estimate", bag, "-o", tmp_path / "ref", "--payload", PAYLOAD_KG)
    assert rc == 0, err
    _same_estimate(tmp_path / "out", tmp_path / "ref")
    assert len(read_estimate(tmp_path / "out").t) == len(ingest(walk_bag).t)


def test_a_log_that_never_grows(tmp_path: Path, run: Run) -> None:
    log = tmp_path / "idle.mcap"
    with log.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="test")
        fh.flush()
        rc, out, err = run("watch", log, "--idle-s", "0.5")
    assert rc == 1 and out == []
    assert err[-1] == (f"swaylab: error: {log} did not grow for 0.5 s: is the recorder "
                       "writing it? (no joint-state sample was read)")


def test_a_log_that_does_not_exist(tmp_path: Path, run: Run) -> None:
    log = tmp_path / "not_yet.mcap"
    rc, out, err = run("watch", log, "--idle-s", "0.5")
    assert rc == 2 and out == [] and len(err) == 1
    assert err[0] == (f"swaylab: error: {log} does not exist; start swaylab watch once the "
                      "recorder has created it, or watch the directory it writes into with "
                      "--follow-dir")


def test_a_file_replaced_under_the_watcher(walk: Path, tmp_path: Path, run: Run) -> None:
    data = walk.read_bytes()
    log = tmp_path / "live.mcap"
    log.write_bytes(data[: len(data) // 3])
    other = tmp_path / "other.mcap"
    other.write_bytes(data[: len(data) // 2])
    th = _later(1.0, lambda: os.replace(other, log))
    rc, _, err = run("watch", log, "--payload", PAYLOAD_KG, "--idle-s", "5")
    th.join()
    assert rc == 1
    assert err[-1].startswith(f"swaylab: error: {log} was replaced by another file")
    assert "--follow-dir" in err[-1]


@pytest.mark.parametrize("legs", ["all", "leg6"])
def test_a_log_of_another_robot(walk: Path, tmp_path: Path, run: Run, legs: str) -> None:
    names = {k: v for k, v in SITE_NAMES.items() if legs == "all" or k.startswith(legs)}
    log = rewrite_mcap(walk, tmp_path / "other.mcap", joints=names)
    rc, _, err = run("watch", log, "--idle-s", "2")
    assert rc == 1
    line = err[-1]
    if legs == "all":
        assert "name none of the 36 joints of ATHLETE" in line
    else:
        assert "lack 6 of the 36 joints of ATHLETE (leg6_hip_yaw, leg6_hip_pitch" in line
    assert min(names.values()) in line and "--robot FILE" in line  # the log's names


def test_a_log_without_joint_states(tmp_path: Path, run: Run) -> None:
    """Only an IMU topic, 6 s of it: the decoder's reason, naming the topics found."""
    log = tmp_path / "imu_only.mcap"
    with log.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("sensor_msgs/msg/Imu", "ros2msg", b"")
        cid = w.register_channel("/imu/data", "cdr", sid)
        for i in range(60):
            w.add_message(cid, log_time=i * 100_000_000, data=bytes(300),
                          publish_time=i * 100_000_000)
        w.finish()
    rc, _, err = run("watch", log, "--idle-s", "1")
    assert rc == 1
    assert err[-1].startswith(f"swaylab: error: {log}: no joint-state topic /joint_states; "
                              "topics found: /imu/data (sensor_msgs/msg/Imu)")


def test_follow_dir_follows_a_replaced_file(walk: Path, tmp_path: Path, run: Run) -> None:
    """With --follow-dir a file replaced under the watcher is said and the new one followed
    (the replaced one's estimate is not written: its bytes are gone)."""
    rec = tmp_path / "rec"
    rec.mkdir()
    data = walk.read_bytes()
    log = rec / "live.mcap"
    log.write_bytes(data[: len(data) // 3])
    other = tmp_path / "other.mcap"
    other.write_bytes(data)
    th = _later(1.0, lambda: os.replace(other, log))
    rc, _, err = run("watch", rec, "--follow-dir", "--payload", PAYLOAD_KG, "--idle-s", "2",
                     "-o", tmp_path / "out")
    th.join()
    assert rc == 0, err
    assert any(f"{log} was replaced by another file" in e and "following the new file" in e
               for e in err)
    assert any(f"the recorder started a new log, {log}; following it" in e for e in err)
    np.testing.assert_array_equal(read_estimate(tmp_path / "out" / "live").t, ingest(walk).t)


def test_a_log_already_written_is_caught_up_with_its_alarms(walk: Path, tmp_path: Path,
                                                            run: Run) -> None:
    """Started on a closed log, the watcher estimates it slice by slice: every joint that
    the whole-log estimate takes clearly over 90 % on a loaded leg warns, at a sample where
    that estimate has it over 88 %."""
    rc, out, err = run("watch", walk, "--jsonl", "--payload", PAYLOAD_KG, "--idle-s", "1",
                       "-o", tmp_path / "out")
    assert rc == 0, err
    est = read_estimate(tmp_path / "out")
    robot = default_robot()
    loaded = est.in_contact[:, robot.leg_of_joint] & est.valid[:, None]
    final = np.where(loaded, est.tau_ratio, -1.0)
    warns = [a for a in map(json.loads, out) if a["level"] == "warn"]
    over = {robot.joint_names[j] for j in np.flatnonzero(final.max(axis=0) >= 0.95)}
    assert over and over <= {a["joint"] for a in warns}
    for a in warns:
        i = int(np.argmin(np.abs(est.t - a["t"])))
        assert final[i, robot.joint_names.index(a["joint"])] >= 0.88
