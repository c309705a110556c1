"""The vectorised JointState / Imu decoders equal rosbags' general deserialiser."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.ingest.decode import GeneralDecoder, imu_fields, joint_fields, stamp_ns
from pipeline.ingest.fastpath import JointStateDecoder, decode_imu, layout
from pipeline.logio.serialize import typestore_for

NAMES = [f"j{k}" for k in range(6)]


def _msg(enc: str, stamp: int, names: list[str], pos: list[float], vel: list[float],
         frame: str = "") -> bytes:
    ts = typestore_for("cdr" if enc == "cdr" else "ros1")
    sec, nsec = divmod(stamp, 1_000_000_000)
    time = ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
    header = (ts.types["std_msgs/msg/Header"](stamp=time, frame_id=frame) if enc == "cdr"
              else ts.types["std_msgs/msg/Header"](seq=7, stamp=time, frame_id=frame))
    msg = ts.types["sensor_msgs/msg/JointState"](
        header=header, name=names, position=np.array(pos, float),
        velocity=np.array(vel, float), effort=np.array(pos, float) * 2)
    ser = ts.serialize_cdr if enc == "cdr" else ts.serialize_ros1
    return bytes(ser(msg, "sensor_msgs/msg/JointState"))


def _general(enc: str) -> GeneralDecoder:
    return GeneralDecoder(typestore_for("cdr" if enc == "cdr" else "ros1"),
                          "sensor_msgs/msg/JointState", enc)


def _mixed_batch(enc: str) -> list[bytes]:
    rng = np.random.default_rng(4)
    out = []
    for i in range(300):
        stamp = 1_700_000_000_000_000_000 + i * 10_000_000
        names, frame = list(NAMES), ""
        if 100 <= i < 120:
            names = NAMES[:4] + NAMES[5:]          # a joint missing
        if 150 <= i < 160:
            names = list(reversed(NAMES))          # same length, other order
        if 200 <= i < 210:
            frame = "base_link"                    # different frame id, longer message
        pos = rng.normal(size=len(names)).tolist()
        vel = [] if 250 <= i < 255 else rng.normal(size=len(names)).tolist()
        if i == 42:
            pos[2] = float("nan")
        out.append(_msg(enc, stamp, names, pos, vel, frame))
    return out


def _reference(enc: str, payloads: list[bytes], joints: list[str]) -> dict[str, Any]:
    gen = _general(enc)
    n, nj = len(payloads), len(joints)
    ref: dict[str, Any] = {k: np.full((n, nj), np.nan) for k in ("pos", "vel", "eff")}
    ref["stamp"] = np.zeros(n, np.int64)
    for i, p in enumerate(payloads):
        msg = gen(p)
        ref["stamp"][i] = stamp_ns(msg)
        names, pos, vel, eff = joint_fields(msg)
        for k, name in enumerate(names):
            if name in joints:
                j = joints.index(name)
                ref["pos"][i, j] = pos[k]
                ref["vel"][i, j] = vel[k] if vel.size else np.nan
                ref["eff"][i, j] = eff[k]
    return ref


@pytest.mark.parametrize("enc", ["cdr", "ros1"])
def test_fast_equals_general_with_layout_changes(enc: str) -> None:
    payloads = _mixed_batch(enc)
    joints = ["j5", "j0", "j1", "j2", "j3", "j4"]
    logs = np.arange(len(payloads), dtype=np.int64)
    fast = JointStateDecoder(enc, joints, _general(enc)).decode(logs, payloads)
    slow = JointStateDecoder(enc, joints, _general(enc), fast=False).decode(logs, payloads)
    ref = _reference(enc, payloads, joints)
    assert fast.fast >= 250 and slow.fast == 0
    for batch in (fast, slow):
        np.testing.assert_array_equal(batch.stamp_ns, ref["stamp"])
        np.testing.assert_array_equal(batch.position, ref["pos"])
        np.testing.assert_array_equal(batch.velocity, ref["vel"])
        np.testing.assert_array_equal(batch.effort, ref["eff"])
        assert batch.missing.tolist() == [0, 0, 0, 0, 0, 20]  # j4
        assert batch.malformed == 0


@pytest.mark.parametrize("enc", ["cdr", "ros1"])
def test_layout_offsets_match_deserialiser(enc: str) -> None:
    payload = _msg(enc, 5, NAMES, [1, 2, 3, 4, 5, 6], [6, 5, 4, 3, 2, 1], frame="odd")
    lay = layout(payload, enc)
    assert lay is not None
    assert list(lay.names) == NAMES
    assert [k for _, k in lay.arrays] == [6, 6, 6]


def test_garbage_and_big_endian_fall_back_or_drop() -> None:
    good = _msg("cdr", 1, NAMES, [0.0] * 6, [0.0] * 6)
    big_endian = b"\x00\x00" + good[2:]       # declared CDR_BE: fast path must not touch it
    garbage = b"\x00\x01\x00\x00" + b"\xff" * 10
    dec = JointStateDecoder("cdr", NAMES, _general("cdr"))
    out = dec.decode(np.arange(3, dtype=np.int64), [good, garbage, big_endian])
    assert out.fast == 1
    assert out.malformed >= 1
    assert out.position.shape[0] == 3 - out.malformed


@pytest.mark.parametrize("enc", ["cdr", "ros1"])
def test_imu_fast_equals_general(enc: str) -> None:
    ts = typestore_for("cdr" if enc == "cdr" else "ros1")
    rng = np.random.default_rng(2)
    payloads = []
    for i in range(50):
        time = ts.types["builtin_interfaces/msg/Time"](sec=100 + i, nanosec=i)
        frame = "imu" if i != 30 else "imu_link_other"
        header = (ts.types["std_msgs/msg/Header"](stamp=time, frame_id=frame) if enc == "cdr"
                  else ts.types["std_msgs/msg/Header"](seq=i, stamp=time, frame_id=frame))
        v = rng.normal(size=10)
        msg = ts.types["sensor_msgs/msg/Imu"](
            header=header,
            orientation=ts.types["geometry_msgs/msg/Quaternion"](x=v[0], y=v[1], z=v[2], w=v[3]),
            orientation_covariance=rng.normal(size=9),
            angular_velocity=ts.types["geometry_msgs/msg/Vector3"](x=v[4], y=v[5], z=v[6]),
            angular_velocity_covariance=rng.normal(size=9),
            linear_acceleration=ts.types["geometry_msgs/msg/Vector3"](x=v[7], y=v[8], z=v[9]),
            linear_acceleration_covariance=rng.normal(size=9))
        ser = ts.serialize_cdr if enc == "cdr" else ts.serialize_ros1
        payloads.append(bytes(ser(msg, "sensor_msgs/msg/Imu")))
    gen = GeneralDecoder(ts, "sensor_msgs/msg/Imu", enc)
    out = decode_imu(np.arange(50, dtype=np.int64), payloads, enc, gen)
    assert out.fast == 49
    ref = np.array([imu_fields(gen(p)) for p in payloads])
    np.testing.assert_array_equal(out.values, ref)
    np.testing.assert_array_equal(out.stamp_ns, [stamp_ns(gen(p)) for p in payloads])


@settings(max_examples=40, deadline=None)
@given(
    enc=st.sampled_from(["cdr", "ros1"]),
    layouts=st.lists(
        st.tuples(st.lists(st.sampled_from(NAMES), unique=True, min_size=1),
                  st.text(alphabet="abc_/", max_size=7), st.booleans()),
        min_size=1, max_size=4),
    picks=st.lists(st.integers(0, 3), min_size=1, max_size=40),
)
def test_fast_equals_general_property(enc: str, layouts: list[tuple[list[str], str, bool]],
                                      picks: list[int]) -> None:
    """Any mix of name subsets/orders, frame ids and empty velocity arrays decodes alike."""
    rng = np.random.default_rng(len(picks))
    payloads = []
    for i, k in enumerate(picks):
        names, frame, no_vel = layouts[k % len(layouts)]
        pos = rng.normal(size=len(names)).tolist()
        payloads.append(_msg(enc, 10**9 + i, names, pos, [] if no_vel else pos, frame))
    logs = np.arange(len(payloads), dtype=np.int64)
    fast = JointStateDecoder(enc, NAMES, _general(enc)).decode(logs, payloads)
    slow = JointStateDecoder(enc, NAMES, _general(enc), fast=False).decode(logs, payloads)
    for key in ("stamp_ns", "position", "velocity", "effort", "missing"):
        np.testing.assert_array_equal(getattr(fast, key), getattr(slow, key))
    assert fast.fast >= 1
