"""Round trips of pipeline.logio.write_log, read back with rosbags and mcap directly (no ingest)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from pipeline.errors import OutputError, UsageError
from pipeline.logio import FORMATS, SensorStreams, write_log
from pipeline.logio.errors import LogExistsError, LogFormatError
from pipeline.logio.synthetic import synthetic_streams

EXT = {"mcap": ".mcap", "ros1": ".bag", "ros2": "", "ros2-mcap": ""}


@pytest.fixture(scope="module")
def streams() -> SensorStreams:
    return synthetic_streams(duration_s=1.0, rate_hz=50.0, imu_rate_hz=100.0, seed=3)


def _stamp_ns(header: object) -> int:
    stamp = header.stamp  # type: ignore[attr-defined]
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _read_anyreader(path: Path) -> dict[str, list[tuple[int, object]]]:
    out: dict[str, list[tuple[int, object]]] = {}
    with AnyReader([path]) as reader:
        for conn, log, raw in reader.messages():
            out.setdefault(conn.topic, []).append((log, reader.deserialize(raw, conn.msgtype)))
    return out


def _check_equal(got: dict[str, list[tuple[int, object]]], s: SensorStreams) -> None:
    js = got["/joint_states"]
    assert [log for log, _ in js] == s.joint_states.log_time_ns.tolist()
    assert [_stamp_ns(m.header) for _, m in js] == s.joint_states.header_stamp_ns.tolist()
    assert list(js[0][1].name) == list(s.joint_states.names)
    np.testing.assert_array_equal(np.array([m.position for _, m in js]), s.joint_states.position)
    np.testing.assert_array_equal(np.array([m.velocity for _, m in js]), s.joint_states.velocity)
    np.testing.assert_array_equal(np.array([m.effort for _, m in js]), s.joint_states.effort)
    assert s.imu is not None
    imu = got["/imu/data"]
    quat = np.array([[m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w]
                     for _, m in imu])
    np.testing.assert_array_equal(quat, s.imu.orientation_xyzw)
    gyro = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z]
                     for _, m in imu])
    np.testing.assert_array_equal(gyro, s.imu.angular_velocity)
    assert [_stamp_ns(m.header) for _, m in imu] == s.imu.header_stamp_ns.tolist()
    for rs in s.ranges:
        rng = got[rs.topic]
        assert [m.header.frame_id for _, m in rng] == list(rs.frame_id)
        np.testing.assert_allclose([m.range for _, m in rng], rs.range_m, rtol=1e-6)


@pytest.mark.parametrize("fmt", FORMATS)
def test_round_trip_anyreader(tmp_path: Path, streams: SensorStreams, fmt: str) -> None:
    path = write_log(streams, tmp_path / f"log{EXT[fmt]}", fmt)
    _check_equal(_read_anyreader(path), streams)


@pytest.mark.parametrize("fmt", FORMATS)
def test_messages_in_log_time_order(tmp_path: Path, streams: SensorStreams, fmt: str) -> None:
    path = write_log(streams, tmp_path / f"log{EXT[fmt]}", fmt)
    with AnyReader([path]) as reader:
        logs = [log for _, log, _ in reader.messages()]
    assert logs == sorted(logs)
    assert len(logs) == 50 + 100 + 12


def test_mcap_reader_and_summary(tmp_path: Path, streams: SensorStreams) -> None:
    path = write_log(streams, tmp_path / "log.mcap", "mcap", chunk_size=4096)
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == "ros2"
        assert header.library.startswith("swaylab ")
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == 162
        assert len(summary.chunk_indexes) > 3
        assert all(c.compression == "zstd" for c in summary.chunk_indexes)
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        got: dict[str, list[tuple[int, object]]] = {}
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            assert message.publish_time == message.log_time
            got.setdefault(channel.topic, []).append((message.log_time, decoded))
    _check_equal(got, streams)


@pytest.mark.parametrize("fmt", FORMATS)
def test_byte_identical_rewrite(tmp_path: Path, streams: SensorStreams, fmt: str) -> None:
    def digest(root: Path) -> dict[str, str]:
        files = sorted(root.rglob("*")) if root.is_dir() else [root]
        return {f.name: hashlib.sha256(f.read_bytes()).hexdigest() for f in files if f.is_file()}

    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    first = write_log(streams, tmp_path / "a" / f"log{EXT[fmt]}", fmt)
    second = write_log(streams, tmp_path / "b" / f"log{EXT[fmt]}", fmt)
    assert digest(first) == digest(second)
    third = write_log(streams, first, fmt, overwrite=True)
    assert digest(third) == digest(second)


def test_refuses_existing_and_leaves_no_temporaries(tmp_path: Path,
                                                    streams: SensorStreams) -> None:
    path = write_log(streams, tmp_path / "log.mcap", "mcap")
    before = path.read_bytes()
    with pytest.raises(LogExistsError, match="overwrite"):
        write_log(streams, path, "mcap")
    assert isinstance(LogExistsError("x"), OutputError)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.mcap"]


def test_bad_arguments_are_usage_errors(tmp_path: Path, streams: SensorStreams) -> None:
    with pytest.raises(LogFormatError, match="unknown format"):
        write_log(streams, tmp_path / "x", "hdf5")
    with pytest.raises(LogFormatError, match="not available"):
        write_log(streams, tmp_path / "x.bag", "ros1", compression="brotli")
    with pytest.raises(LogFormatError, match="unknown key"):
        write_log(streams, tmp_path / "x.mcap", "mcap", topics={"jointstates": "/js"})
    with pytest.raises(OutputError, match="does not exist"):
        write_log(streams, tmp_path / "missing" / "x.mcap", "mcap")
    assert issubclass(LogFormatError, UsageError)
    assert list(tmp_path.iterdir()) == []


def test_topic_overrides(tmp_path: Path, streams: SensorStreams) -> None:
    path = write_log(streams, tmp_path / "x.bag", "ros1",
                     topics={"joint_states": "/robot/joints", "corner_heights": "/ch"})
    with AnyReader([path]) as reader:
        topics = {c.topic for c in reader.connections}
    assert topics == {"/robot/joints", "/imu/data", "/ch", "/calibration/tire_compression"}
