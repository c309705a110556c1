"""``swaylab inspect`` and ``swaylab ingest`` through pipeline.cli.main and the console script."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from pipeline.cli.main import main
from pipeline.cli.progress import Progress
from pipeline.logio import SensorStreams, write_log


@pytest.fixture
def log(tmp_path: Path, streams: SensorStreams) -> Path:
    return write_log(streams, tmp_path / "walk.mcap", "mcap")


def test_inspect_json(log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["inspect", str(log), "--json"]) == 0
    out = capsys.readouterr()
    info = json.loads(out.out)
    topics = {t["topic"]: t for t in info["topics"]}
    assert topics["/joint_states"]["count"] == 100
    assert topics["/joint_states"]["type"] == "sensor_msgs/msg/JointState"
    assert topics["/imu/data"]["rate_hz"] == pytest.approx(100.0)
    assert info["mapping"]["joint_states"]["found"]
    assert info["missing"] == []
    assert info["time_span_s"][1] - info["time_span_s"][0] == pytest.approx(1.99)
    assert "inspect walk.mcap" in out.err  # the final progress line


def test_inspect_table_lists_missing_roles(tmp_path: Path, streams: SensorStreams,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    only_joints = SensorStreams(streams.joint_states)
    path = write_log(only_joints, tmp_path / "j.bag", "ros1")
    assert main(["inspect", str(path)]) == 0
    out = capsys.readouterr().out
    assert "/joint_states" in out and "ros1" in out
    assert "imu               /imu/data" in out and "MISSING" in out


@pytest.mark.parametrize("ext", [".parquet", ".csv", ".npz"])
def test_ingest_writes_by_extension(log: Path, tmp_path: Path, streams: SensorStreams,
                                    ext: str, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / f"tel{ext}"
    assert main(["ingest", str(log), "-o", str(out)]) == 0
    captured = capsys.readouterr()
    assert f"wrote {out}" in captured.out
    assert "112/312 msgs" not in captured.err and "312/312 msgs" in captured.err
    q = streams.joint_states.position
    if ext == ".parquet":
        table = pq.read_table(out)
        meta = json.loads(table.schema.metadata[b"swaylab.metadata"])
        ranges = json.loads(table.schema.metadata[b"swaylab.ranges"])
        frame = table.to_pandas()
        assert meta["message_counts"]["/joint_states"] == 100
        assert ranges["corner_heights"]["1"]["range_m"] == pytest.approx([1.9])
    elif ext == ".csv":
        frame = pd.read_csv(out)
        side = json.loads((tmp_path / "tel.csv.meta.json").read_text())
        assert side["metadata"]["format"].startswith("mcap")
    else:
        with np.load(out, allow_pickle=False) as npz:
            np.testing.assert_array_equal(npz["q"], q)
            assert json.loads(str(npz["metadata_json"]))["duration_s"] == pytest.approx(1.98)
            assert npz["corner_2_range_m"][0] == pytest.approx(1.91)
        return
    np.testing.assert_array_equal(frame["q.leg1_hip_yaw"].to_numpy(), q[:, 0])
    np.testing.assert_array_equal(frame["q.leg6_ankle_roll"].to_numpy(), q[:, 35])
    assert {"imu.qw", "gyro.z", "accel.x", "t", "stamp_ns"} <= set(frame.columns)


def test_ingest_refuses_existing_output(log: Path, tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "tel.npz"
    assert main(["ingest", str(log), "-o", str(out)]) == 0
    first = out.read_bytes()
    out.write_bytes(first[:-1] + b"x")  # a previous output (a zip), changed
    assert main(["ingest", str(log), "-o", str(out)]) == 1
    assert "exists; pass --overwrite" in capsys.readouterr().err
    assert out.read_bytes() == first[:-1] + b"x"
    assert main(["ingest", str(log), "-o", str(out), "--overwrite"]) == 0
    assert out.read_bytes() == first
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_errors_are_one_line(tmp_path: Path, log: Path,
                             capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["ingest", str(tmp_path / "nope.mcap"), "-o", str(tmp_path / "o.npz")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("swaylab: error: ") and "nope.mcap" in err[-1]
    assert "Traceback" not in "\n".join(err)
    assert main(["ingest", str(log), "-o", str(tmp_path / "o.xlsx")]) == 2
    assert main(["ingest", str(log), "-o", str(tmp_path / "o.npz"),
                 "--joint-states", "/nothing"]) == 1
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert "/nothing" in line and "/joint_states (sensor_msgs/msg/JointState)" in line
    assert main(["ingest", str(log), "-o", str(tmp_path / "o.npz"), "--msg", "bad"]) == 2
    bad_toml = tmp_path / "m.toml"
    bad_toml.write_text("[topics]\njoint_states = 3\n")
    assert main(["inspect", str(log), "--mapping", str(bad_toml)]) == 1
    assert "m.toml" in capsys.readouterr().err


def test_console_script_subprocess(log: Path, tmp_path: Path) -> None:
    exe = Path(sys.executable).with_name("swaylab")
    if not exe.exists():
        pytest.skip(f"console script not installed next to {sys.executable}")
    out = tmp_path / "t.parquet"
    done = subprocess.run([str(exe), "ingest", str(log), "-o", str(out)], capture_output=True,
                          text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr
    assert out.exists()
    assert "312/312 msgs" in done.stderr  # not a TTY: only the final line
    assert "\r" not in done.stderr
    bad = subprocess.run([str(exe), "inspect", str(tmp_path / "missing.bag")],
                         capture_output=True, text=True, timeout=60, check=False)
    assert bad.returncode == 1
    assert bad.stderr.count("\n") == 1 and "missing.bag" in bad.stderr


def test_progress_printer() -> None:
    import io

    stream = io.StringIO()
    with Progress(10, "demo", stream=stream) as bar:
        for _ in range(10):
            bar.update()
    assert stream.getvalue().count("\n") == 1
    assert "10/10 msgs" in stream.getvalue() and "100%" in stream.getvalue()
