"""Simulated logs read back with rosbags' AnyReader and with the mcap reader directly (no
swaylab ingest), their sidecar follows docs/formats.md, and a rerun is byte-identical."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from pipeline.robot.model import Robot
from pipeline.simulate.config import SimulationConfig
from pipeline.simulate.output import write_simulation
from pipeline.simulate.run import Simulation, simulate
from pipeline.simulate.truth import TRUTH_ARRAYS, read_truth, sidecar_paths
from pipeline.statics.springs import Springs
from tests.simulate._plans import tiny_plan

NAMES = {"mcap": "walk.mcap", "ros1": "walk.bag", "ros2": "walk_ros2"}


def _stamp_ns(header: object) -> int:
    stamp = header.stamp  # type: ignore[attr-defined]
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


@pytest.mark.parametrize("fmt", ["mcap", "ros1", "ros2"])
def test_log_reads_back_with_anyreader(fmt: str, short_sim: Simulation, tmp_path: Path) -> None:
    log, npz, js_path = write_simulation(short_sim, tmp_path / NAMES[fmt], fmt)
    got: dict[str, list[tuple[int, object]]] = {}
    with AnyReader([log]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, stamp, raw in reader.messages():
            got.setdefault(conn.topic, []).append((stamp, reader.deserialize(raw, conn.msgtype)))
    assert types == {"/joint_states": "sensor_msgs/msg/JointState",
                     "/imu/data": "sensor_msgs/msg/Imu"}
    s = short_sim.streams
    js = got["/joint_states"]
    assert [log_t for log_t, _ in js] == s.joint_states.log_time_ns.tolist()
    assert [_stamp_ns(m.header) for _, m in js] == s.joint_states.header_stamp_ns.tolist()
    assert list(js[0][1].name) == list(s.joint_states.names)
    pos = np.array([m.position for _, m in js])
    np.testing.assert_array_equal(pos, s.joint_states.position)
    # the log's encoders are the truth plus 0.01 deg noise; its stamps are the truth clock
    assert np.abs(pos - short_sim.truth.q).max() < np.deg2rad(0.01) * 6
    stamps = np.array([_stamp_ns(m.header) for _, m in js])
    np.testing.assert_allclose(stamps * 1e-9, np.load(npz)["t"], rtol=0, atol=5e-7)
    imu = got["/imu/data"]
    assert len(imu) == len(s.imu)  # type: ignore[arg-type]
    quat = np.array([[m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w]
                     for _, m in imu])
    np.testing.assert_array_equal(quat, s.imu.orientation_xyzw)  # type: ignore[union-attr]
    assert json.loads(js_path.read_text())["format"] == fmt


def test_mcap_direct_read_summary_and_zstd_chunks(short_sim: Simulation, tmp_path: Path) -> None:
    log, _, _ = write_simulation(short_sim, tmp_path / "walk.mcap", "mcap")
    with log.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        assert header.profile == "ros2"
        assert summary is not None and summary.statistics is not None
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {s.name for s in summary.schemas.values()} == {"sensor_msgs/msg/JointState",
                                                              "sensor_msgs/msg/Imu"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        assert summary.chunk_indexes and all(ci.compression == "zstd"
                                             for ci in summary.chunk_indexes)
        assert all(ci.message_index_offsets for ci in summary.chunk_indexes)
        n_js = summary.statistics.channel_message_counts
        counts = {summary.channels[c].topic: n for c, n in n_js.items()}
        assert counts == {"/joint_states": len(short_sim.streams.joint_states),
                          "/imu/data": len(short_sim.streams.imu)}  # type: ignore[arg-type]
        efforts = [msg.effort for _, ch, _, msg in reader.iter_decoded_messages(
            topics=["/joint_states"])]
    effort = np.array(efforts)
    np.testing.assert_array_equal(effort, short_sim.streams.joint_states.effort)
    with log.open("rb") as fh:  # every chunk really is zstd-compressed
        records = StreamReader(fh, emit_chunks=True, validate_crcs=True).records
        chunks = [r for r in records if isinstance(r, Chunk)]
    assert chunks and {c.compression for c in chunks} == {"zstd"}


def test_calibration_log_has_range_topics(calibration_sim: Simulation, tmp_path: Path) -> None:
    log, _, _ = write_simulation(calibration_sim, tmp_path / "cal.mcap", "mcap")
    frames: dict[str, set[str]] = {}
    with log.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(
                topics=["/calibration/corner_heights", "/calibration/tire_compression"]):
            frames.setdefault(channel.topic, set()).add(msg.header.frame_id)
            assert msg.radiation_type == 1
    assert frames == {"/calibration/corner_heights": {f"corner_{k}" for k in range(1, 7)},
                      "/calibration/tire_compression": {f"tire_{k}" for k in range(1, 7)}}


def test_sidecar_follows_design(short_sim: Simulation, tmp_path: Path, athlete: Robot,
                                springs: Springs) -> None:
    log, npz_path, json_path = write_simulation(short_sim, tmp_path / "walk.mcap", "mcap")
    assert (npz_path, json_path) == sidecar_paths(log)
    assert npz_path.name == "walk.truth.npz" and json_path.name == "walk.truth.json"
    n = len(short_sim.streams.joint_states)
    with np.load(npz_path) as z:
        assert sorted(z.files) == sorted(TRUTH_ARRAYS)
        shapes = {k: z[k].shape for k in z.files}
        assert z["in_contact"].dtype == bool and z["forces"].dtype == np.float64
    assert shapes == {"t": (n,), "base_pose": (n, 7), "q": (n, 36), "forces": (n, 6, 3),
                      "in_contact": (n, 6), "tau": (n, 36), "tau_ratio": (n, 36)}
    truth, meta = read_truth(log)
    np.testing.assert_array_equal(truth.tau, short_sim.truth.tau)
    for key in ("springs", "payload_kg", "seed", "gait", "moves", "config", "torque_bias_nm",
                "format"):
        assert key in meta
    assert meta["springs"]["model"] == "linear"
    np.testing.assert_array_equal(meta["springs"]["k_zz"], springs.k_zz_n_per_m)
    assert [m["label"] for m in meta["moves"]] == ["↑1", "→1", "↓1", "↔"]
    assert all(m["t_start"] < m["t_end"] for m in meta["moves"])
    assert meta["moves"][0]["t_start"] >= truth.t[0] and meta["moves"][-1]["t_end"] <= truth.t[-1]
    # the sidecar names of the other formats
    assert sidecar_paths(tmp_path / "a.bag")[0].name == "a.truth.npz"
    assert sidecar_paths(tmp_path / "a_ros2")[1].name == "a_ros2.truth.json"


def _digest(path: Path) -> str:
    h = hashlib.sha256()
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    for p in files:
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()


@pytest.mark.parametrize("fmt", ["mcap", "ros2"])
def test_same_seed_gives_byte_identical_files(fmt: str, athlete: Robot, springs: Springs,
                                              tmp_path: Path) -> None:
    digests = []
    for run in ("a", "b"):
        sim = simulate(athlete, tiny_plan(athlete), springs, SimulationConfig(seed=9))
        (tmp_path / run).mkdir()
        paths = write_simulation(sim, tmp_path / run / NAMES[fmt], fmt)
        digests.append([_digest(p) for p in paths])
    assert digests[0] == digests[1]
    other = simulate(athlete, tiny_plan(athlete), springs, SimulationConfig(seed=10))
    (tmp_path / "c").mkdir()
    paths = write_simulation(other, tmp_path / "c" / NAMES[fmt], fmt)
    assert _digest(paths[0]) != digests[0][0]
