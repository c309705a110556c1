"""Content defects: repaired and flagged in the metadata, or refused with a named error."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pytest

from pipeline.ingest import ingest
from pipeline.ingest.errors import MissingJointError, PositionUnitsError
from pipeline.logio import SensorStreams, write_log
from pipeline.logio.synthetic import synthetic_streams
from pipeline.robot.names import default_joint_names
from tests._support import with_joint_states


def test_out_of_order_and_duplicates(tmp_path: Path, streams: SensorStreams) -> None:
    js = streams.joint_states
    order = np.arange(len(js))
    order[[10, 11]] = [11, 10]        # two messages logged in swapped order
    order[[40, 43]] = [43, 40]
    stamp = js.header_stamp_ns[order].copy()
    pos = js.position[order].copy()
    stamp[60] = stamp[59]             # an exact duplicate stamp (resent message)
    pos[60] = pos[59]
    s = with_joint_states(streams, header_stamp_ns=stamp, position=pos,
                     velocity=js.velocity[order], effort=js.effort[order])
    tel = ingest(write_log(s, tmp_path / "x.mcap", "mcap"))
    meta = tel.metadata
    # stamps below the running maximum: s10 after s11, then s41, s42, s40 after s43
    assert meta.out_of_order["/joint_states"] == 4
    assert meta.duplicates["/joint_states"] == 1
    assert np.all(np.diff(tel.stamp_ns) > 0)
    keep = np.delete(np.arange(len(js)), 60)
    np.testing.assert_array_equal(tel.stamp_ns, js.header_stamp_ns[keep])
    np.testing.assert_array_equal(tel.q, js.position[keep])
    assert any("out of order" in w for w in meta.warnings)
    assert any("duplicate" in w for w in meta.warnings)


def test_nan_positions_interpolated_and_counted(tmp_path: Path, streams: SensorStreams) -> None:
    pos = streams.joint_states.position.copy()
    pos[20, 3] = np.nan
    pos[21, 3] = np.nan
    s = with_joint_states(streams, position=pos)
    tel = ingest(write_log(s, tmp_path / "x.mcap", "mcap"))
    name = default_joint_names()[3]
    assert tel.metadata.nan_samples == {name: 2}
    assert np.isfinite(tel.q).all()
    t = tel.t
    expect = np.interp(t[20:22], t[[19, 22]], pos[[19, 22], 3])
    np.testing.assert_allclose(tel.q[20:22, 3], expect, atol=1e-9)
    assert any(name in w and "NaN" in w for w in tel.metadata.warnings)


def test_joint_missing_from_some_messages(
        tmp_path: Path, joint_mcap: Callable[[Path, Sequence[object]], Path]) -> None:
    names = list(default_joint_names())
    gone = "leg2_knee_roll"
    msgs = []
    for i in range(50):
        stamp = 1_000_000_000 + i * 20_000_000
        use = [n for n in names if not (10 <= i < 15 and n == gone)]
        msgs.append((stamp, stamp + 1000, use, [0.01 * i] * len(use)))
    tel = ingest(joint_mcap(tmp_path / "x.mcap", msgs))
    assert tel.metadata.missing_joint_samples == {gone: 5}
    assert tel.metadata.nan_samples == {}
    j = names.index(gone)
    np.testing.assert_allclose(tel.q[:, j], 0.01 * np.arange(50), atol=1e-12)
    assert any(gone in w and "missing" in w for w in tel.metadata.warnings)


def test_joint_never_logged_is_an_error(tmp_path: Path, streams: SensorStreams) -> None:
    path = write_log(streams, tmp_path / "x.mcap", "mcap")
    names = (*default_joint_names(), "leg7_hip_yaw")
    with pytest.raises(MissingJointError, match=r"leg7_hip_yaw .*/joint_states.*--joint-names"):
        ingest(path, joint_names=names)


def test_clock_jump_repaired(tmp_path: Path, streams: SensorStreams) -> None:
    js = streams.joint_states
    stamp = js.header_stamp_ns.copy()
    stamp[50:60] += 100_000_000_000   # the sensor clock jumps 100 s for ten messages
    tel = ingest(write_log(with_joint_states(streams, header_stamp_ns=stamp), tmp_path / "x.mcap",
                           "mcap"))
    assert tel.metadata.clock_jumps["/joint_states"] == 10
    np.testing.assert_array_equal(tel.stamp_ns, js.header_stamp_ns)
    np.testing.assert_array_equal(tel.q, js.position)
    assert any("jumped" in w for w in tel.metadata.warnings)


def test_degrees_are_refused_naming_the_joint(tmp_path: Path, streams: SensorStreams) -> None:
    pos = streams.joint_states.position.copy()
    pos[:, 7] = np.rad2deg(pos[:, 7])
    path = write_log(with_joint_states(streams, position=pos), tmp_path / "x.mcap", "mcap")
    with pytest.raises(PositionUnitsError, match=r"x\.mcap.*/joint_states.*leg2_hip_pitch.*rad"):
        ingest(path)


def test_gap_flagged(tmp_path: Path, streams: SensorStreams) -> None:
    js = streams.joint_states
    keep = np.r_[0:30, 45:len(js)]
    s = with_joint_states(streams, header_stamp_ns=js.header_stamp_ns[keep],
                     log_time_ns=js.log_time_ns[keep], position=js.position[keep],
                     velocity=js.velocity[keep], effort=js.effort[keep])
    tel = ingest(write_log(s, tmp_path / "x.mcap", "mcap"))
    gaps = [g for g in tel.metadata.gaps if g.topic == "/joint_states"]
    assert len(gaps) == 1
    assert gaps[0].end_s - gaps[0].start_s == pytest.approx(0.32)


def test_imu_clock_offset_estimated_and_applied(tmp_path: Path) -> None:
    ref = synthetic_streams(duration_s=2.0, rate_hz=50.0, seed=5)
    off = synthetic_streams(duration_s=2.0, rate_hz=50.0, seed=5, imu_offset_ns=250_000_000)
    a = ingest(write_log(ref, tmp_path / "a.mcap", "mcap"))
    b = ingest(write_log(off, tmp_path / "b.mcap", "mcap"))
    assert b.metadata.imu_clock_offset_s == pytest.approx(-0.25)
    assert b.metadata.imu_clock_offset_applied
    assert not a.metadata.imu_clock_offset_applied
    np.testing.assert_allclose(b.imu_quat_xyzw, a.imu_quat_xyzw, atol=1e-12)
    np.testing.assert_allclose(b.gyro, a.gyro, atol=1e-12)


def test_invalid_quaternions_dropped(tmp_path: Path, streams: SensorStreams) -> None:
    from pipeline.logio import ImuStream

    imu = streams.imu
    assert imu is not None
    quat = imu.orientation_xyzw.copy()
    quat[5] = 0.0
    quat[6] = np.nan
    s = SensorStreams(streams.joint_states,
                      ImuStream(imu.header_stamp_ns, imu.log_time_ns, quat,
                                imu.angular_velocity, imu.linear_acceleration), ())
    tel = ingest(write_log(s, tmp_path / "x.mcap", "mcap"))
    assert tel.metadata.dropped["/imu/data"] == 2
    assert np.isfinite(tel.imu_quat_xyzw).all()
    np.testing.assert_allclose(np.linalg.norm(tel.imu_quat_xyzw, axis=1), 1.0)


def test_one_publisher_per_leg_is_merged(
        tmp_path: Path, joint_mcap: Callable[[Path, Sequence[object]], Path]) -> None:
    names = list(default_joint_names())
    msgs = []
    for i in range(20):
        stamp = 1_000_000_000 + i * 20_000_000
        for leg in range(6):  # each leg publishes its 6 joints with the same stamp
            part = names[6 * leg:6 * leg + 6]
            msgs.append((stamp, stamp + 1000 + leg, part, [0.01 * i + leg] * 6))
    tel = ingest(joint_mcap(tmp_path / "x.mcap", msgs))
    assert len(tel) == 20
    expect = 0.01 * np.arange(20)[:, None] + np.repeat(np.arange(6), 6)[None, :]
    np.testing.assert_allclose(tel.q, expect, atol=1e-12)
    assert tel.metadata.merged_partial == {"/joint_states": 100}
    assert tel.metadata.duplicates["/joint_states"] == 0
    assert tel.metadata.missing_joint_samples == {}


def test_imu_clock_drift_estimated(tmp_path: Path) -> None:
    from pipeline.logio import ImuStream

    ref = synthetic_streams(duration_s=20.0, rate_hz=50.0, seed=6, ranges=False)
    imu = ref.imu
    assert imu is not None
    true_ns = imu.header_stamp_ns
    rel = (true_ns - true_ns[0]).astype(float)
    skewed = true_ns + 13_700_000 + np.round(40e-6 * rel).astype(np.int64)  # ahead, fast
    off = SensorStreams(ref.joint_states, ImuStream(skewed, imu.log_time_ns,
                                                    imu.orientation_xyzw, imu.angular_velocity,
                                                    imu.linear_acceleration), ())
    a = ingest(write_log(SensorStreams(ref.joint_states, imu, ()), tmp_path / "a.mcap", "mcap"))
    b = ingest(write_log(off, tmp_path / "b.mcap", "mcap"))
    meta = b.metadata
    assert meta.imu_clock_offset_s == pytest.approx(-0.0137, abs=2e-5)
    assert meta.imu_clock_drift_ppm == pytest.approx(-40.0, abs=0.5)
    assert meta.imu_clock_offset_applied
    np.testing.assert_allclose(b.gyro, a.gyro, atol=1e-5)
    assert any("ahead of the joint clock" in w for w in meta.warnings)
