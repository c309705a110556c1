"""``swaylab watch --robot`` on another robot: the shipped quadruped standing still, its
torque ratios against the spring-mass truth of the log (thesis eqs. 2.1-2.14, 2.19)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pipeline.robot.model import default_robot_file, load_robot_file
from tests.cli._standing import write_standing_log
from tests.live._procs import Run

QUAD_FILE = default_robot_file().with_name("quadruped.toml")


def test_quadruped_standing_watched_with_its_joints(tmp_path: Path, run: Run) -> None:
    quad = load_robot_file(QUAD_FILE)
    log = tmp_path / "quad.mcap"
    truth = write_standing_log(quad, log, seconds=3.0)
    ratio = np.abs(truth.tau_nm / quad.tau_max_nm)  # every foot loaded: all joints count
    crit = int(np.argmax(ratio))
    warn = 0.5 * float(ratio.max())
    rc, out, err = run("watch", log, "--robot", QUAD_FILE, "--jsonl", "--warn", f"{warn:.6f}",
                       "--fail", "5", "--idle-s", "2")
    assert rc == 0, err
    rows = [json.loads(line) for line in out]
    status = [r for r in rows if r["level"] == "status"]
    assert status and status[-1]["joint"] == quad.joint_names[crit]
    assert abs(status[-1]["ratio"] - ratio[crit]) < 0.01
    alarms = [r for r in rows if r["level"] == "warn"]
    names = {r["joint"] for r in alarms}
    assert len(names) == len(alarms)  # standing still: one alarm per joint over the level
    must = {quad.joint_names[j] for j in np.flatnonzero(ratio >= warn + 0.02)}
    may = {quad.joint_names[j] for j in np.flatnonzero(ratio >= warn - 0.02)}
    assert must and must <= names <= may
    for r in alarms:
        assert abs(r["ratio"] - ratio[quad.joint_names.index(r["joint"])]) < 0.01
    assert any("loaded 1 2 3 4" in e for e in err)
