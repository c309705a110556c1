"""Ingest the shipped simulated logs and cross-check against their ground-truth sidecars.

The simulator (sample_logs/README.md) writes positions = truth + 0.01° noise, truth ``t`` =
joint header stamps, and an IMU clock +13.7 ms ahead running +40 ppm fast: ingest must
recover all three independently of how the simulator wrote them. Skipped where a log is absent.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipeline.ingest import ingest

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
LOGS = ["walk_reference.mcap", "walk_reference_ros1.bag", "walk_reference_ros2",
        "calibration.mcap"]


@pytest.mark.parametrize("name", LOGS)
def test_sample_log_matches_truth(name: str) -> None:
    log = SAMPLES / name
    truth_path = SAMPLES / f"{name.split('.')[0]}.truth.npz"
    if not log.exists() or not truth_path.exists():
        pytest.skip(f"{log} or its truth sidecar is absent")
    tel = ingest(log)
    with np.load(truth_path, allow_pickle=False) as truth:
        t, q = truth["t"], truth["q"]
    assert tel.t.shape == t.shape
    np.testing.assert_allclose(tel.t, t, rtol=0, atol=1e-6)
    err = tel.q - q
    assert np.sqrt(np.mean(err**2)) < 3 * np.deg2rad(0.01)   # noise is 0.01° per sample
    assert np.abs(err).max() < 8 * np.deg2rad(0.01)
    meta = tel.metadata
    assert meta.imu_clock_offset_s == pytest.approx(-0.0137, abs=5e-4)
    assert meta.imu_clock_drift_ppm == pytest.approx(-40.0, abs=3.0)
    assert np.isfinite(tel.imu_quat_xyzw).all()
    if name.startswith("calibration"):
        assert sorted(tel.corner_heights) == [1, 2, 3, 4, 5, 6]
        assert sorted(tel.tire_compressions) == [1, 2, 3, 4, 5, 6]


def test_range_topic_rate_is_one_sensors_rate() -> None:
    """Six lasers on one topic, a round of readings at 5 Hz while still: the topic's rate is the
    sensors' 5 Hz, not the spacing of the six readings inside a round."""
    tel = ingest(SAMPLES / "calibration.mcap")
    rates = tel.metadata.rates_hz
    for topic in ("/calibration/corner_heights", "/calibration/tire_compression"):
        assert abs(rates[topic] - 5.0) < 0.05, rates
