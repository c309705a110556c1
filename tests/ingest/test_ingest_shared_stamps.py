"""Several sensors on one topic with one shared header stamp per round (ordinary ROS practice):
each (stamp, frame_id) is its own reading, in every format and on both ingest paths.

The calibration logs here are written directly with :mod:`pipeline.logio`: the six corner
lasers (``corner_1`` .. ``corner_6``) and the six tire sensors (``tire_k``) publish one round
per stamp, 247 rounds (1,482 readings per topic), the rounds' messages logged in a shuffled
sensor order. A real duplicate (the same sensor twice at one stamp) is still one reading.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.ingest import ingest
from pipeline.ingest.stream import stream_to_file
from pipeline.logio import RangeStream, SensorStreams, write_log
from pipeline.logio.synthetic import T0_NS_DEFAULT, synthetic_streams
from pipeline.logio.topics import CORNER_HEIGHTS_TOPIC, TIRE_COMPRESSION_TOPIC

ROUNDS = 247
SENSORS = 6
ROUND_PERIOD_NS = 8_000_000


def round_ranges(prefix: str, topic: str, base_m: float, seed: int) -> RangeStream:
    """``ROUNDS`` rounds of ``SENSORS`` readings; every reading of a round has the round's
    stamp; range of sensor k in round r = base + 0.01 k + 1e-4 r (m), so each is unique."""
    rng = np.random.default_rng(seed)
    stamps, logs, frames, values = [], [], [], []
    for r in range(ROUNDS):
        stamp = T0_NS_DEFAULT + 50_000_000 + r * ROUND_PERIOD_NS
        for j, k in enumerate(rng.permutation(SENSORS) + 1):
            stamps.append(stamp)
            logs.append(stamp + 2_000_000 + 10_000 * j)
            frames.append(f"{prefix}_{k}")
            values.append(base_m + 0.01 * k + 1e-4 * r)
    return RangeStream(topic, np.array(stamps), np.array(logs), tuple(frames), np.array(values))


@pytest.fixture(scope="module")
def calibration_streams() -> SensorStreams:
    base = synthetic_streams(duration_s=2.5, rate_hz=50.0, imu_rate_hz=100.0, ranges=False,
                             seed=4)
    return SensorStreams(base.joint_states, base.imu,
                         (round_ranges("corner", CORNER_HEIGHTS_TOPIC, 1.9, 1),
                          round_ranges("tire", TIRE_COMPRESSION_TOPIC, 0.02, 2)))


def expected(k: int, base_m: float) -> np.ndarray:
    return np.float32(base_m + 0.01 * k + 1e-4 * np.arange(ROUNDS)).astype(np.float64)


FORMATS = [("mcap", "cal.mcap"), ("ros1", "cal.bag"), ("ros2", "cal_ros2")]


@pytest.mark.parametrize(("fmt", "name"), FORMATS)
def test_every_reading_arrives_in_its_own_series(tmp_path: Path, fmt: str, name: str,
                                                 calibration_streams: SensorStreams) -> None:
    log = write_log(calibration_streams, tmp_path / name, fmt)
    tel = ingest(log)
    stamps = T0_NS_DEFAULT + 50_000_000 + np.arange(ROUNDS) * ROUND_PERIOD_NS
    for series, base in ((tel.corner_heights, 1.9), (tel.tire_compressions, 0.02)):
        assert sorted(series) == list(range(1, SENSORS + 1))
        assert sum(s.range_m.size for s in series.values()) == ROUNDS * SENSORS
        for k, s in series.items():
            np.testing.assert_array_equal(s.range_m, expected(k, base))
            np.testing.assert_allclose(s.t, stamps * 1e-9, rtol=0, atol=1e-6)
    meta = tel.metadata
    for topic in (CORNER_HEIGHTS_TOPIC, TIRE_COMPRESSION_TOPIC):
        assert meta.message_counts[topic] == ROUNDS * SENSORS
        assert meta.duplicates[topic] == 0
        assert meta.rates_hz[topic] == pytest.approx(1e9 / ROUND_PERIOD_NS)
    assert not any("duplicate" in w for w in meta.warnings), meta.warnings


def test_streamed_export_keeps_every_reading(tmp_path: Path,
                                             calibration_streams: SensorStreams) -> None:
    log = write_log(calibration_streams, tmp_path / "cal.mcap", "mcap")
    res = stream_to_file(log, tmp_path / "cal.csv", window_s=0.5)
    import json

    side = json.loads(res.files[1].read_text())
    corners = side["ranges"]["corner_heights"]
    assert sorted(corners, key=int) == [str(k) for k in range(1, SENSORS + 1)]
    for k, s in corners.items():
        np.testing.assert_array_equal(s["range_m"], expected(int(k), 1.9))
    assert len(pd.read_csv(res.files[0])) == len(calibration_streams.joint_states)


def test_same_sensor_twice_at_one_stamp_is_a_duplicate(tmp_path: Path,
                                                       calibration_streams: SensorStreams
                                                       ) -> None:
    corners = calibration_streams.ranges[0]
    again = RangeStream(corners.topic,
                        np.concatenate([corners.header_stamp_ns, corners.header_stamp_ns[:3]]),
                        np.concatenate([corners.log_time_ns, corners.log_time_ns[:3] + 5]),
                        corners.frame_id + corners.frame_id[:3],
                        np.concatenate([corners.range_m, [9.0, 9.0, 9.0]]))
    streams = SensorStreams(calibration_streams.joint_states, calibration_streams.imu,
                            (again,))
    tel = ingest(write_log(streams, tmp_path / "dup.mcap", "mcap"))
    assert tel.metadata.duplicates[CORNER_HEIGHTS_TOPIC] == 3
    assert sum(s.range_m.size for s in tel.corner_heights.values()) == ROUNDS * SENSORS
    assert all(s.range_m.max() < 9.0 for s in tel.corner_heights.values())  # first kept
