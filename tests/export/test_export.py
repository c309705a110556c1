"""``swaylab export``: the MCAP is read back with the mcap library's ROS 2 decoder and with
rosbags (both using only the definitions embedded in the file), and checked against the
source log, the estimate, and statics (the contact forces carry the robot's weight)."""

from __future__ import annotations

import json
import shutil
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.rosbag1 import Reader as Ros1Reader
from rosbags.rosbag2 import Reader as Ros2Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from pipeline.cli.main import main
from pipeline.estimate import Estimate, estimate_log
from pipeline.export import export_mcap
from pipeline.export.clock import cdr_header_stamps
from pipeline.export.topics import estimate_topics
from pipeline.ingest import ingest
from pipeline.logio import write_log
from pipeline.logio.serialize import typestore_for
from pipeline.robot.model import default_robot
from pipeline.simulate import SimulationConfig, build_plan, simulate, true_springs, write_simulation

from .conftest import read_ros2

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
G = 9.80665


def _by_topic(path: Path) -> dict[str, list[Any]]:
    out: dict[str, list[Any]] = defaultdict(list)
    for m in read_ros2(path):
        out[m.topic].append(m)
    return out


def _raw(path: Path, topic: str) -> list[tuple[int, bytes]]:
    with path.open("rb") as f:
        return [(msg.log_time, msg.data) for _s, _c, msg in
                make_reader(f).iter_messages(topics=[topic])]


@pytest.fixture(scope="module")
def walk(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Estimate]:
    """The sample reference walk exported, and its estimate computed here."""
    out = tmp_path_factory.mktemp("export") / "walk.mcap"
    log = SAMPLES / "walk_reference.mcap"
    export_mcap(log, out)
    return log, out, estimate_log(log, default_robot())  # what every command estimates


def test_mcap_reader_gets_raw_and_estimate_topics(walk: tuple[Path, Path, Estimate]) -> None:
    log, out, est = walk
    topics = _by_topic(out)
    assert _raw(out, "/joint_states") == _raw(log, "/joint_states")  # copied byte for byte
    assert len(_raw(out, "/imu/data")) == len(_raw(log, "/imu/data"))
    n = len(est)
    for leg in range(6):
        msgs = topics[f"/swaylab/contact_force/leg{leg + 1}"]
        assert len(msgs) == n and msgs[0].ros_msg.header.frame_id == "world"
        f = np.array([[m.ros_msg.wrench.force.x, m.ros_msg.wrench.force.y,
                       m.ros_msg.wrench.force.z] for m in msgs])
        np.testing.assert_allclose(f, est.forces[:, leg], rtol=0, atol=1e-9, equal_nan=True)
    fz = np.array([[m.ros_msg.wrench.force.z for m in topics[f"/swaylab/contact_force/leg{k}"]]
                   for k in range(1, 7)]).sum(axis=0)
    weight = default_robot().total_mass_kg * G
    ok = est.valid
    assert ok.mean() > 0.9
    np.testing.assert_allclose(fz[ok], weight, rtol=2e-3)  # statics: the feet carry the robot

    ratio = topics["/swaylab/torque_ratio/estimated"]
    assert list(ratio[0].ros_msg.name) == list(est.joint_names)
    np.testing.assert_allclose([m.ros_msg.effort for m in ratio], est.tau_ratio, atol=0,
                               equal_nan=True)
    meas = topics["/swaylab/torque_ratio/measured"]
    np.testing.assert_allclose([m.ros_msg.effort for m in meas], est.tau_ratio_measured,
                               equal_nan=True)
    both = np.array([m.ros_msg.data for m in topics["/swaylab/max_torque_ratio"]])
    np.testing.assert_allclose(both[:, 0], est.max_tau_ratio, equal_nan=True)
    loaded = np.array([list(m.ros_msg.data) for m in topics["/swaylab/loaded_feet"]], bool)
    np.testing.assert_array_equal(loaded, est.in_contact)
    pose = np.array([[p.ros_msg.pose.position.x, p.ros_msg.pose.position.y,
                      p.ros_msg.pose.position.z, p.ros_msg.pose.orientation.x,
                      p.ros_msg.pose.orientation.y, p.ros_msg.pose.orientation.z,
                      p.ros_msg.pose.orientation.w] for p in topics["/swaylab/body_pose"]])
    np.testing.assert_allclose(pose, est.base_pose, equal_nan=True)

    # every estimate message sits at the log time of the joint-state message it came from
    js = _raw(log, "/joint_states")
    log_of_stamp = dict(zip(cdr_header_stamps([d for _t, d in js]).tolist(),
                            [t for t, _d in js], strict=True))
    for m in topics["/swaylab/body_pose"]:
        st = m.ros_msg.header.stamp
        assert m.log_time_ns == log_of_stamp[st.sec * 1_000_000_000 + st.nanosec]
    with out.open("rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert meta["swaylab"]["source_log"] == "walk_reference.mcap"
    assert json.loads(meta["swaylab"]["estimate_topics"])[0] == "/swaylab/body_pose"
    moves = [json.loads(m.ros_msg.data) for m in topics["/swaylab/moves"]]
    assert [mv["index"] for mv in moves] == [m.index for m in est.moves]
    assert moves[3]["kind"] == est.moves[3].kind and moves[3]["leg"] == est.moves[3].leg


def test_rosbags_reads_it_from_embedded_definitions(walk: tuple[Path, Path, Estimate]) -> None:
    _log, out, est = walk
    with Ros2Reader(out) as reader:
        store = get_typestore(Stores.EMPTY)
        for conn in reader.connections:
            store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        conns = [c for c in reader.connections
                 if c.topic in ("/swaylab/contact_force/leg3", "/swaylab/moves", "/imu/data")]
        got: dict[str, list[Any]] = defaultdict(list)
        for conn, _t, data in reader.messages(connections=conns):
            got[conn.topic].append(store.deserialize_cdr(data, conn.msgtype))
    fz = np.array([m.wrench.force.z for m in got["/swaylab/contact_force/leg3"]])
    np.testing.assert_allclose(fz, est.forces[:, 2, 2], equal_nan=True)
    assert [json.loads(m.data)["t_start"] for m in got["/swaylab/moves"]] == \
        pytest.approx([m.t_start for m in est.moves])
    quat = np.array([[m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w]
                     for m in got["/imu/data"]])
    np.testing.assert_allclose(np.linalg.norm(quat, axis=1), 1.0, atol=1e-6)


def test_ros1_bag_is_converted_to_cdr(tmp_path: Path) -> None:
    """A ROS 1 bag at 100 Hz joint states: its messages come out as CDR with the same values."""
    robot = default_robot()
    sim = simulate(robot, build_plan(robot, "reference", n_steps=1),
                   true_springs(6, np.random.default_rng(8)),
                   SimulationConfig(seed=8, joint_rate_hz=100.0))
    bag, _npz, _js = write_simulation(sim, tmp_path / "walk.bag", "ros1")
    out = tmp_path / "walk.mcap"
    result = export_mcap(bag, out)
    assert "/joint_states" in result.raw_topics
    ts1 = typestore_for("ros1")
    with Ros1Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == "/joint_states"]
        src = [ts1.deserialize_ros1(d, c.msgtype) for c, _t, d in reader.messages(conns)]
    got = [m.ros_msg for m in read_ros2(out, topics=["/joint_states"])]
    assert len(got) == len(src) == len(sim.truth.t)
    np.testing.assert_array_equal([g.position for g in got], [s.position for s in src])
    assert [g.header.stamp.nanosec for g in got] == [s.header.stamp.nanosec for s in src]
    forces = list(read_ros2(out, topics=["/swaylab/contact_force/leg1"]))
    assert len(forces) == len(src)
    with Ros2Reader(out) as reader:  # rosbags too: one definition per type name, all Humble's
        defs = {c.msgtype: c.msgdef.data for c in reader.connections}
        store = get_typestore(Stores.EMPTY)
        for name, text in defs.items():
            store.register(get_types_from_msg(text, name))
        conn = next(c for c in reader.connections if c.topic == "/joint_states")
        first = store.deserialize_cdr(next(reader.messages(connections=[conn]))[2], conn.msgtype)
    assert not hasattr(first.header, "seq")
    np.testing.assert_array_equal(first.position, src[0].position)


def test_cli_refuses_bad_outputs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "walk.mcap"
    shutil.copy(SAMPLES / "walk_sway.mcap", log)
    before = log.read_bytes()
    assert main(["export", str(log), "-o", str(tmp_path / "x.csv")]) == 2
    assert main(["export", str(log), "-o", str(log), "--overwrite"]) == 1
    assert "input" in capsys.readouterr().err
    assert log.read_bytes() == before
    other = tmp_path / "notes.mcap"
    other.write_text("my notes")
    assert main(["export", str(log), "-o", str(other), "--overwrite"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not an earlier swaylab export output" in err
    assert other.read_text() == "my notes"
    assert main(["export", str(log), "-o", str(tmp_path / "out.mcap")]) == 0
    assert main(["export", str(log), "-o", str(tmp_path / "out.mcap")]) == 1
    assert "exists" in capsys.readouterr().err
    # an export of an export: the earlier estimate topics are replaced, not doubled
    again = export_mcap(tmp_path / "out.mcap", tmp_path / "again.mcap")
    assert not any(t.startswith("/swaylab/") for t in again.raw_topics)
    with (tmp_path / "again.mcap").open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    topics = [c.topic for c in summary.channels.values()]
    assert len(topics) == len(set(topics)) and "/swaylab/moves" in topics


def test_batched_cdr_equals_rosbags_per_message(walk: tuple[Path, Path, Estimate]) -> None:
    """Every estimate topic's bytes, sample by sample, equal rosbags' own serialisation."""
    _log, _out, est = walk
    ts = typestore_for("cdr")
    t = ts.types
    stamps = ingest(SAMPLES / "walk_reference.mcap").stamp_ns
    topics = {x.topic: x for x in estimate_topics(est, stamps, stamps)}

    def header(i: int) -> Any:
        sec, nsec = divmod(int(stamps[i]), 1_000_000_000)
        return t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](
            sec=sec, nanosec=nsec), frame_id="world")

    vec = t["geometry_msgs/msg/Vector3"]
    lay = t["std_msgs/msg/MultiArrayLayout"]
    dim = t["std_msgs/msg/MultiArrayDimension"]
    empty = np.zeros(0)
    for i in range(0, len(est), 97):
        p = est.base_pose[i].tolist()
        f = est.forces[i, 4].tolist()
        expect = {
            "/swaylab/body_pose": t["geometry_msgs/msg/PoseStamped"](
                header=header(i), pose=t["geometry_msgs/msg/Pose"](
                    position=t["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]),
                    orientation=t["geometry_msgs/msg/Quaternion"](x=p[3], y=p[4], z=p[5],
                                                                  w=p[6]))),
            "/swaylab/contact_force/leg5": t["geometry_msgs/msg/WrenchStamped"](
                header=header(i), wrench=t["geometry_msgs/msg/Wrench"](
                    force=vec(x=f[0], y=f[1], z=f[2]), torque=vec(x=0.0, y=0.0, z=0.0))),
            "/swaylab/joint_torque/measured": t["sensor_msgs/msg/JointState"](
                header=header(i), name=list(est.joint_names), position=empty, velocity=empty,
                effort=est.tau_measured[i].astype(float)),
            "/swaylab/max_torque_ratio": t["std_msgs/msg/Float64MultiArray"](
                layout=lay(dim=[dim(label="estimated,measured", size=2, stride=2)],
                           data_offset=0),
                data=np.array([est.max_tau_ratio[i], est.max_tau_ratio_measured[i]], float)),
            "/swaylab/loaded_feet": t["std_msgs/msg/UInt8MultiArray"](
                layout=lay(dim=[dim(label="leg", size=6, stride=6)], data_offset=0),
                data=est.in_contact[i].astype(np.uint8)),
        }
        for topic, msg in expect.items():
            assert topics[topic].payloads[i] == bytes(ts.serialize_cdr(msg, msg.__msgtype__))


def test_cli_mapping_for_other_topic_names(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    robot = default_robot()
    sim = simulate(robot, build_plan(robot, "reference", n_steps=1),
                   true_springs(6, np.random.default_rng(9)), SimulationConfig(seed=9))
    log = write_log(sim.streams, tmp_path / "renamed.mcap", "mcap",
                    topics={"joint_states": "/athlete/joints"})
    out = tmp_path / "out.mcap"
    assert main(["export", str(log), "-o", str(out), "--joint-states", "/joint_states"]) == 1
    assert "/joint_states" in capsys.readouterr().err  # a topic asked for is never replaced
    assert main(["export", str(log), "-o", str(out)]) == 0  # the log's only JointState topic
    assert ("/athlete/joints (sensor_msgs/JointState): used as the joint states topic"
            in capsys.readouterr().out)
    auto = tmp_path / "auto.mcap"
    auto.write_bytes(out.read_bytes())
    assert main(["export", str(log), "-o", str(out), "--joint-states", "/athlete/joints",
                 "--overwrite"]) == 0
    ratios = _raw(out, "/swaylab/max_torque_ratio")
    assert ratios and ratios == _raw(auto, "/swaylab/max_torque_ratio")
    joints = [t for t, _d in _raw(out, "/athlete/joints")]
    forces = [t for t, _d in _raw(out, "/swaylab/contact_force/leg2")]
    assert len(joints) == sim.truth.t.size and forces == joints  # same log times, one each
