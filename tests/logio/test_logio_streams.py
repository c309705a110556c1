"""Validation of the sensor-stream containers."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.errors import InputValueError
from pipeline.logio import ImuStream, JointStateStream, RangeStream, SensorStreams
from pipeline.logio.errors import StreamValueError


def _js(n: int = 4, j: int = 2) -> JointStateStream:
    t = np.arange(n, dtype=np.int64) * 10
    return JointStateStream(t, t, ("a", "b")[:j], np.zeros((n, j)), np.zeros((n, j)),
                            np.zeros((n, j)))


def test_valid_streams_are_read_only_copies() -> None:
    pos = np.zeros((4, 2))
    t = np.arange(4, dtype=np.int64)
    js = JointStateStream(t, t, ("a", "b"), pos, pos, pos)
    pos[0, 0] = 1.0
    assert js.position[0, 0] == 0.0
    with pytest.raises(ValueError, match="read-only"):
        js.position[0, 0] = 2.0
    assert len(js) == 4
    assert js.header_stamp_ns.dtype == np.int64


def test_nan_data_allowed_but_not_nan_stamps() -> None:
    t = np.arange(3, dtype=np.int64)
    pos = np.full((3, 1), np.nan)
    JointStateStream(t, t, ("a",), pos, pos, pos)
    with pytest.raises(StreamValueError, match="not finite"):
        JointStateStream(np.array([0.0, np.nan, 2.0]), t, ("a",), pos, pos, pos)
    with pytest.raises(StreamValueError, match="whole nanoseconds"):
        JointStateStream(np.array([0.5, 1.0, 2.0]), t, ("a",), pos, pos, pos)
    with pytest.raises(StreamValueError, match=r"\[0, "):
        JointStateStream(-t - 1, t, ("a",), pos, pos, pos)


def test_shape_errors_name_the_field() -> None:
    t = np.arange(3, dtype=np.int64)
    with pytest.raises(StreamValueError, match="position: expected shape"):
        JointStateStream(t, t, ("a", "b"), np.zeros((3, 1)), np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(StreamValueError, match="log_time_ns has 2"):
        JointStateStream(t, t[:2], ("a",), np.zeros((3, 1)), np.zeros((3, 1)), np.zeros((3, 1)))
    with pytest.raises(StreamValueError, match="duplicate joint"):
        JointStateStream(t, t, ("a", "a"), np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(StreamValueError, match="orientation_xyzw"):
        ImuStream(t, t, np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)))
    with pytest.raises(StreamValueError, match="one entry per message"):
        RangeStream("/r", t, t, ("corner_1",), np.zeros(3))
    with pytest.raises(StreamValueError, match="start with '/'"):
        RangeStream("r", t, t, ("c",) * 3, np.zeros(3))
    assert issubclass(StreamValueError, InputValueError)


def test_sensor_streams_checks_members() -> None:
    t = np.arange(2, dtype=np.int64)
    r = RangeStream("/r", t, t, ("c", "c"), np.zeros(2))
    with pytest.raises(StreamValueError, match="duplicate topics"):
        SensorStreams(_js(), None, (r, r))
    with pytest.raises(StreamValueError, match="JointStateStream"):
        SensorStreams(None, None)  # type: ignore[arg-type]
    s = SensorStreams(_js(), None, [r])  # type: ignore[arg-type]
    assert isinstance(s.ranges, tuple)
