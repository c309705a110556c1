"""The bounded-memory streaming export (:mod:`pipeline.ingest.stream`) against ``ingest()``.

Small logs with a 0.5 s window (many windows); defects are spread so that some fall on window
edges. The streamed Parquet / CSV read back with pandas must equal the in-memory arrays and the
metadata must be the same; a failing log must leave nothing behind.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from pipeline.cli.main import main
from pipeline.ingest import ingest
from pipeline.ingest import windows as windows_mod
from pipeline.ingest.errors import (
    EmptyLogError,
    MissingJointError,
    MissingTopicError,
    PositionUnitsError,
)
from pipeline.ingest.export import telemetry_frame
from pipeline.ingest.stream import ingest_to_file, stream_to_file
from pipeline.logio import ImuStream, SensorStreams, write_log
from pipeline.logio.synthetic import synthetic_streams
from pipeline.robot.names import default_joint_names
from tests._support import with_joint_states

WINDOW = 0.5
NAMES = default_joint_names()


def _read(out: Path) -> pd.DataFrame:
    return pd.read_parquet(out) if out.suffix == ".parquet" else pd.read_csv(out)


def _same(log: Path, out: Path, atol: float = 1e-12, **kw: object) -> None:
    """Streamed file == ingest() arrays (NaN where NaN), metadata equal."""
    meta = ingest_to_file(log, out, window_s=WINDOW, **kw)  # type: ignore[arg-type]
    tel = ingest(log, **kw)  # type: ignore[arg-type]
    ref, got = telemetry_frame(tel), _read(out)
    assert list(got.columns) == list(ref.columns)
    np.testing.assert_array_equal(got["stamp_ns"].to_numpy(), tel.stamp_ns)
    np.testing.assert_allclose(got.to_numpy(float), ref.to_numpy(float), rtol=0, atol=atol)
    assert meta.to_dict() == tel.metadata.to_dict()
    assert not [p for p in out.parent.iterdir() if p.name.endswith(".tmp")]


@pytest.fixture(params=[False, True], ids=["batch8192", "batch64"])
def batches(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> bool:
    """Readers' batch size: the default (one batch per topic here) or 64 messages, so joint
    and IMU batches interleave as in a long log."""
    if request.param:
        from pipeline.ingest.readers import mcap_reader, ros1_salvage, rosbags_reader
        for mod in (mcap_reader, ros1_salvage, rosbags_reader):
            monkeypatch.setattr(mod, "_BATCH", 64)
    return bool(request.param)


@pytest.fixture(scope="module")
def base() -> SensorStreams:
    """6 s of 50 Hz joint states and 100 Hz IMU: 12 windows of 0.5 s."""
    return synthetic_streams(duration_s=6.0, rate_hz=50.0, imu_rate_hz=100.0, seed=3)


@pytest.mark.parametrize("ext", [".parquet", ".csv"])
@pytest.mark.parametrize("fmt", ["mcap", "ros1", "ros2"])
def test_clean_log_equals_in_memory(tmp_path: Path, base: SensorStreams, fmt: str,
                                    ext: str, batches: bool) -> None:
    log = write_log(base, tmp_path / ("x.bag" if fmt == "ros1" else "x"), fmt)  # type: ignore
    _same(log, tmp_path / f"out{ext}")


def test_parquet_row_groups_and_footer(tmp_path: Path, base: SensorStreams) -> None:
    log = write_log(base, tmp_path / "x.mcap", "mcap")
    res = stream_to_file(log, tmp_path / "o.parquet", window_s=WINDOW)
    f = pq.ParquetFile(res.files[0])
    assert f.metadata.num_row_groups >= 8 and f.metadata.num_rows == res.rows == 300
    md = f.schema_arrow.metadata
    assert json.loads(md[b"swaylab.metadata"])["message_counts"]["/joint_states"] == 300
    assert json.loads(md[b"swaylab.ranges"])["corner_heights"]["1"]["range_m"] == pytest.approx(
        [1.9])
    csv = stream_to_file(log, tmp_path / "o.csv", window_s=WINDOW)
    side = json.loads(csv.files[1].read_text())
    assert side["metadata"] == json.loads(md[b"swaylab.metadata"])


def _defective(base: SensorStreams) -> SensorStreams:
    """Out-of-order, duplicate and partial stamps, NaN runs (one longer than 3 windows), a
    clock jump, an NaN velocity run, and invalid IMU samples, every ~0.5 s."""
    js = base.joint_states
    n = len(js)
    order = np.arange(n)
    for i in range(24, n - 3, 25):        # swapped pairs near every 0.5 s edge
        order[[i, i + 2]] = [i + 2, i]
    stamp = js.header_stamp_ns[order].copy()
    pos, vel = js.position[order].copy(), js.velocity[order].copy()
    for i in range(37, n, 50):            # resent messages: exact duplicate stamps
        stamp[i], pos[i] = stamp[i - 1], pos[i - 1]
    stamp[130] += 7_000_000_000            # a jumped header stamp (repaired from log time)
    pos[20:45, 3] = np.nan                # across a window edge
    pos[60:230, 7] = np.nan               # longer than three windows
    pos[:12, 9] = np.nan                  # at the start: held from the first value
    pos[-8:, 11] = np.nan                 # at the end: held from the last value
    vel[95:110, 2] = np.nan
    imu = base.imu
    assert imu is not None
    quat = imu.orientation_xyzw.copy()
    quat[[99, 100, 301]] = 0.0
    istamp = imu.header_stamp_ns.copy()
    istamp[[150, 151]] = istamp[[151, 150]]
    istamp[400] = istamp[399]
    s = with_joint_states(base, header_stamp_ns=stamp, position=pos, velocity=vel,
                effort=js.effort[order])
    return SensorStreams(s.joint_states, ImuStream(istamp, imu.log_time_ns, quat,
                                                   imu.angular_velocity,
                                                   imu.linear_acceleration), base.ranges)


@pytest.mark.parametrize("ext", [".parquet", ".csv"])
def test_defects_across_window_edges(tmp_path: Path, base: SensorStreams, ext: str,
                                     batches: bool) -> None:
    log = write_log(_defective(base), tmp_path / "x.mcap", "mcap")
    _same(log, tmp_path / f"out{ext}")
    meta = ingest_to_file(log, tmp_path / f"again{ext}", window_s=0.13)
    assert meta.to_dict() == ingest(log).metadata.to_dict()
    assert meta.out_of_order["/joint_states"] > 0 and meta.duplicates["/joint_states"] > 0
    assert meta.out_of_order["/imu/data"] == 1 and meta.duplicates["/imu/data"] == 1
    assert meta.clock_jumps["/joint_states"] == 1 and meta.dropped["/imu/data"] == 3
    assert meta.nan_samples[NAMES[7]] > 150 and meta.nan_samples[NAMES[9]] == 12


def test_partial_messages_and_missing_joints(
        tmp_path: Path, joint_mcap: Callable[[Path, Sequence[object]], Path]) -> None:
    msgs = []
    for i in range(200):                  # 4 s at 50 Hz, one publisher per leg
        stamp = 1_000_000_000 + i * 20_000_000
        for leg in range(6):
            part = list(NAMES[6 * leg:6 * leg + 6])
            if leg == 2 and 40 <= i < 90:  # a joint absent for a second
                part = part[1:]
            msgs.append((stamp, stamp + 1000 + leg, part, [0.001 * i + 0.1 * leg] * len(part)))
    _same(joint_mcap(tmp_path / "x.mcap", msgs), tmp_path / "o.parquet")


def test_imu_clock_offset_applied(tmp_path: Path, batches: bool) -> None:
    s = synthetic_streams(duration_s=6.0, rate_hz=50.0, seed=5, imu_offset_ns=250_000_000)
    _same(write_log(s, tmp_path / "x.mcap", "mcap"), tmp_path / "o.parquet")


def test_imu_clock_drift_documented_tolerance(tmp_path: Path, batches: bool) -> None:
    """An applied, drifting IMU clock model is re-fitted as the log is read: the joint
    columns stay identical, the IMU columns within 5e-4 (1e-4 measured)."""
    ref = synthetic_streams(duration_s=20.0, rate_hz=50.0, seed=6, ranges=False)
    imu = ref.imu
    assert imu is not None
    rel = (imu.header_stamp_ns - imu.header_stamp_ns[0]).astype(float)
    skewed = imu.header_stamp_ns + 13_700_000 + np.round(40e-6 * rel).astype(np.int64)
    s = SensorStreams(ref.joint_states, ImuStream(skewed, imu.log_time_ns, imu.orientation_xyzw,
                                                  imu.angular_velocity,
                                                  imu.linear_acceleration), ())
    log = write_log(s, tmp_path / "x.mcap", "mcap")
    meta = ingest_to_file(log, tmp_path / "o.parquet", window_s=WINDOW)
    tel = ingest(log)
    got, ref_frame = _read(tmp_path / "o.parquet"), telemetry_frame(tel)
    imu_cols = [c for c in got.columns if c.startswith(("imu.", "gyro.", "accel."))]
    np.testing.assert_array_equal(got.drop(columns=imu_cols), ref_frame.drop(columns=imu_cols))
    np.testing.assert_allclose(got[imu_cols], ref_frame[imu_cols], rtol=0, atol=5e-4)
    assert meta.to_dict() == tel.metadata.to_dict()


@pytest.mark.parametrize("ext", [".parquet", ".csv"])
def test_failures_leave_no_output(tmp_path: Path, base: SensorStreams, ext: str) -> None:
    deg = write_log(with_joint_states(base, position=np.rad2deg(base.joint_states.position) * 3),
                    tmp_path / "deg.mcap", "mcap")
    out = tmp_path / "out" / f"o{ext}"
    out.parent.mkdir()
    with pytest.raises(PositionUnitsError):
        ingest_to_file(deg, out, window_s=WINDOW)
    good = write_log(base, tmp_path / "g.mcap", "mcap")
    with pytest.raises(MissingJointError, match="never in"):
        ingest_to_file(good, out, joint_names=[*NAMES, "leg7_hip"], window_s=WINDOW)
    with pytest.raises(MissingTopicError):
        ingest_to_file(good, out, window_s=WINDOW,
                       mapping=ingest.__globals__["TopicMapping"]().with_overrides(
                           topics={"joint_states": "/nope"}))
    assert list(out.parent.iterdir()) == []


def test_empty_joint_topic(tmp_path: Path,
                           joint_mcap: Callable[[Path, Sequence[object]], Path]) -> None:
    with pytest.raises(EmptyLogError):
        ingest_to_file(joint_mcap(tmp_path / "e.mcap", []), tmp_path / "o.csv")
    assert not (tmp_path / "o.csv").exists()


def test_hold_cap_bounds_a_long_nan_run(tmp_path: Path, base: SensorStreams,
                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """Beyond the hold cap the run is written holding the last value (documented)."""
    pos = base.joint_states.position.copy()
    pos[50:250, 4] = np.nan
    log = write_log(with_joint_states(base, position=pos), tmp_path / "x.mcap", "mcap")
    monkeypatch.setattr(windows_mod, "HOLD_BYTES", 100 * (8 * 3 * 36 + 8))  # 100 rows
    ingest_to_file(log, tmp_path / "o.parquet", window_s=WINDOW)
    got, ref = _read(tmp_path / "o.parquet"), telemetry_frame(ingest(log))
    col = f"q.{NAMES[4]}"
    assert np.isfinite(got[col]).all()
    np.testing.assert_array_equal(got.drop(columns=col), ref.drop(columns=col))
    np.testing.assert_array_equal(got[col][:50], ref[col][:50])
    assert got[col][50] == pos[49, 4]  # held, not interpolated
    pos[:, 6] = np.nan
    pos[200:, 6] = 0.1  # first finite after the cap: refused in the streamed export
    log = write_log(with_joint_states(base, position=pos), tmp_path / "y.mcap", "mcap")
    with pytest.raises(MissingJointError):
        ingest_to_file(log, tmp_path / "y.parquet", window_s=WINDOW)


def test_npz_goes_in_memory(tmp_path: Path, base: SensorStreams) -> None:
    log = write_log(base, tmp_path / "x.mcap", "mcap")
    res = stream_to_file(log, tmp_path / "o.npz", window_s=WINDOW)
    with np.load(res.files[0], allow_pickle=False) as npz:
        np.testing.assert_array_equal(npz["q"], base.joint_states.position)


def test_cli_streams_parquet(tmp_path: Path, base: SensorStreams,
                             capsys: pytest.CaptureFixture[str]) -> None:
    log = write_log(base, tmp_path / "x.mcap", "mcap")
    out = tmp_path / "o.parquet"
    assert main(["ingest", str(log), "-o", str(out), "--window-s", "0.5"]) == 0
    cap = capsys.readouterr()
    assert "300 samples x 36 joints" in cap.out and f"wrote {out}" in cap.out
    assert "/" in cap.err and "msgs" in cap.err  # the progress bar's final line
    np.testing.assert_array_equal(_read(out).to_numpy(float),
                                  telemetry_frame(ingest(log)).to_numpy(float))
    assert main(["ingest", str(log), "-o", str(tmp_path / "z.csv"), "--window-s", "0"]) != 0


def test_message_far_behind_in_file_order_is_dropped_and_warned(
        tmp_path: Path, joint_mcap: Callable[[Path, Sequence[object]], Path],
        monkeypatch: pytest.MonkeyPatch) -> None:
    from pipeline.ingest.readers import mcap_reader

    monkeypatch.setattr(mcap_reader, "_BATCH", 64)
    msgs = [(1_000_000_000 + i * 20_000_000, 1_000_001_000 + i * 20_000_000, NAMES,
             [0.001 * i] * 36) for i in range(300)]
    msgs.append(msgs.pop(50))  # logged at 2 s, stored after the 7 s message
    log = joint_mcap(tmp_path / "x.mcap", msgs)
    res = stream_to_file(log, tmp_path / "o.parquet", window_s=WINDOW)
    tel = ingest(log)
    assert res.rows == len(tel) - 1
    np.testing.assert_array_equal(_read(tmp_path / "o.parquet")["stamp_ns"],
                                  np.delete(tel.stamp_ns, 50))
    assert any("dropped (streamed)" in w for w in res.metadata.warnings)
    assert res.metadata.dropped == {"/joint_states": 1}
