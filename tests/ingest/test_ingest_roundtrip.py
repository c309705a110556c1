"""SensorStreams -> every format -> ingest recovers the arrays; detection by content."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.ingest import TopicMapping, ingest
from pipeline.ingest.formats import detect
from pipeline.logio import SensorStreams, write_log
from pipeline.robot.names import default_joint_names

CASES = [("mcap", ".mcap", "zstd"), ("mcap", ".mcap", "lz4"), ("ros1", ".bag", "zstd"),
         ("ros1", ".bag", "none"), ("ros2", "", "zstd"), ("ros2", "", "none"),
         ("ros2-mcap", "", "zstd")]


@pytest.mark.parametrize(("fmt", "ext", "compression"), CASES)
def test_ingest_recovers_streams(tmp_path: Path, streams: SensorStreams, fmt: str, ext: str,
                                 compression: str) -> None:
    path = write_log(streams, tmp_path / f"log{ext}", fmt, compression=compression)
    tel = ingest(path)
    js, imu = streams.joint_states, streams.imu
    assert imu is not None
    assert tel.joint_names == default_joint_names()
    np.testing.assert_array_equal(tel.stamp_ns, js.header_stamp_ns)
    np.testing.assert_allclose(tel.t, js.header_stamp_ns * 1e-9, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(tel.q, js.position)
    np.testing.assert_array_equal(tel.qd, js.velocity)
    np.testing.assert_array_equal(tel.effort, js.effort)
    # IMU at 100 Hz, joints at 50 Hz on the same clock: every joint stamp is an IMU stamp
    rows = np.searchsorted(imu.header_stamp_ns, js.header_stamp_ns)
    ref = Rotation.from_quat(imu.orientation_xyzw[rows])
    got = Rotation.from_quat(tel.imu_quat_xyzw)
    assert np.max((ref.inv() * got).magnitude()) < 1e-7
    np.testing.assert_allclose(tel.gyro, imu.angular_velocity[rows], atol=1e-12)
    np.testing.assert_allclose(tel.accel, imu.linear_acceleration[rows], atol=1e-12)
    assert sorted(tel.corner_heights) == [1, 2, 3, 4, 5, 6]
    assert sorted(tel.tire_compressions) == [1, 2, 3, 4, 5, 6]
    np.testing.assert_allclose(tel.corner_heights[3].range_m, [1.92], rtol=1e-6)
    np.testing.assert_allclose(tel.tire_compressions[6].range_m, [0.025], rtol=1e-6)
    meta = tel.metadata
    assert meta.fast_decoded == len(js) + len(imu)
    assert meta.message_counts["/joint_states"] == len(js)
    assert meta.rates_hz["/joint_states"] == pytest.approx(50.0)
    assert meta.rates_hz["/imu/data"] == pytest.approx(100.0)
    assert meta.imu_clock_offset_s == pytest.approx(0.0)
    assert meta.warnings == []
    assert meta.lost == [] and meta.gaps == []
    assert meta.duration_s == pytest.approx(2.0 - 0.02)


def test_imu_between_samples_is_slerped(tmp_path: Path, streams: SensorStreams) -> None:
    """Shift joint stamps half an IMU period: attitude must be the slerp midpoint."""
    from pipeline.logio import JointStateStream

    js = streams.joint_states
    shifted = JointStateStream(js.header_stamp_ns + 5_000_000, js.log_time_ns + 5_000_000,
                               js.names, js.position, js.velocity, js.effort)
    s = SensorStreams(shifted, streams.imu, ())
    tel = ingest(write_log(s, tmp_path / "x.mcap", "mcap"))
    assert streams.imu is not None
    q = streams.imu.orientation_xyzw
    rows = np.searchsorted(streams.imu.header_stamp_ns, js.header_stamp_ns)
    a, b = Rotation.from_quat(q[rows]), Rotation.from_quat(q[rows + 1])
    mid = a * Rotation.from_rotvec((a.inv() * b).as_rotvec() / 2)
    got = Rotation.from_quat(tel.imu_quat_xyzw)
    assert np.max((mid.inv() * got).magnitude()) < 1e-9
    gyro = streams.imu.angular_velocity
    np.testing.assert_allclose(tel.gyro, (gyro[rows] + gyro[rows + 1]) / 2, atol=1e-12)
    assert tel.metadata.imu_samples_outside == 0
    late = JointStateStream(js.header_stamp_ns + 15_000_000, js.log_time_ns + 15_000_000,
                            js.names, js.position, js.velocity, js.effort)
    tel = ingest(write_log(SensorStreams(late, streams.imu, ()), tmp_path / "y.mcap", "mcap"))
    assert np.isnan(tel.imu_quat_xyzw[-1]).all()  # beyond the last IMU sample
    assert np.isfinite(tel.imu_quat_xyzw[:-1]).all()
    assert tel.metadata.imu_samples_outside == 1


def test_format_detected_from_content_not_extension(tmp_path: Path,
                                                    streams: SensorStreams) -> None:
    mcap = write_log(streams, tmp_path / "log.mcap", "mcap")
    disguised = tmp_path / "log.bag"
    shutil.copy(mcap, disguised)
    assert detect(disguised).fmt == "mcap"
    bag = write_log(streams, tmp_path / "real.bag", "ros1")
    renamed = tmp_path / "real.mcap"
    shutil.copy(bag, renamed)
    assert detect(renamed).fmt == "ros1"
    np.testing.assert_array_equal(ingest(renamed).q, ingest(disguised).q)
    bagdir = write_log(streams, tmp_path / "bag2", "ros2")
    (bagdir / "metadata.yaml").unlink()
    from pipeline.ingest.errors import UnknownFormatError

    with pytest.raises(UnknownFormatError, match="reindex"):
        detect(bagdir)
    assert detect(write_log(streams, tmp_path / "bag3", "ros2-mcap")).fmt == "ros2-mcap"


def test_mapping_override_and_joint_order(tmp_path: Path, streams: SensorStreams) -> None:
    path = write_log(streams, tmp_path / "x.mcap", "mcap",
                     topics={"joint_states": "/robot/joints", "imu": "/xsens"})
    toml = tmp_path / "site.toml"
    toml.write_text('[topics]\njoint_states = "/robot/joints"\nimu = "/xsens"\n')
    mapping = TopicMapping.from_toml(toml)
    names = tuple(reversed(default_joint_names()))
    tel = ingest(path, mapping, joint_names=names)
    np.testing.assert_array_equal(tel.q, streams.joint_states.position[:, ::-1])
    assert tel.metadata.topics["imu"] == "/xsens"
    no_imu = ingest(path, mapping.with_overrides(topics={"imu": ""}))
    assert np.isnan(no_imu.imu_quat_xyzw).all()
    assert "imu" not in no_imu.metadata.topics


def test_progress_counts_messages(tmp_path: Path, streams: SensorStreams) -> None:
    path = write_log(streams, tmp_path / "x.mcap", "mcap")
    calls: list[tuple[int, int]] = []
    ingest(path, progress=lambda done, total: calls.append((done, total)))
    assert calls[-1] == (100 + 200 + 12, 100 + 200 + 12)
    assert [d for d, _ in calls] == sorted(d for d, _ in calls)


def test_sqlite_bag_without_definitions_uses_builtin_types(tmp_path: Path,
                                                           streams: SensorStreams) -> None:
    import sqlite3

    bag = write_log(streams, tmp_path / "bag", "ros2", compression="none")
    db = next(bag.glob("*.db3"))
    con = sqlite3.connect(db)
    con.execute("DELETE FROM message_definitions")  # as in bags of older ROS 2 distros
    con.commit()
    con.close()
    tel = ingest(bag)
    np.testing.assert_array_equal(tel.q, streams.joint_states.position)
