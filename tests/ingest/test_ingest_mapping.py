"""Topic mapping (TOML, flags), custom message types (embedded or .msg), ros1-profile MCAP,
and export details (atomic, confined, by extension)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from pipeline.ingest import TopicMapping, ingest
from pipeline.ingest.errors import ExportError, MappingError, MessageDefinitionError
from pipeline.ingest.export import write_telemetry
from pipeline.logio import SensorStreams, write_log
from pipeline.logio.serialize import typestore_for

CUSTOM = "athlete_msgs/msg/JointTelemetry"
CUSTOM_MSG = """std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] effort
uint32 motor_temperature_c
"""


def test_toml_and_flags(tmp_path: Path) -> None:
    toml = tmp_path / "m.toml"
    toml.write_text('[topics]\nimu = "/xsens/imu"\ncorner_heights = ""\n'
                    f'[types]\n"{CUSTOM}" = "msg/JointTelemetry.msg"\n')
    with pytest.raises(MappingError, match=r"JointTelemetry\.msg does not exist"):
        TopicMapping.from_toml(toml)
    (tmp_path / "msg").mkdir()
    (tmp_path / "msg" / "JointTelemetry.msg").write_text(CUSTOM_MSG)
    m = TopicMapping.from_toml(toml)
    assert m.imu == "/xsens/imu" and m.corner_heights == "" and m.joint_states == "/joint_states"
    assert m.msg_files == ((CUSTOM, tmp_path / "msg" / "JointTelemetry.msg"),)
    assert "corner_heights" not in m.topics()
    m2 = m.with_overrides(topics={"imu": "/imu2", "joint_states": None})
    assert m2.imu == "/imu2" and m2.joint_states == "/joint_states"
    for bad, match in (('[topics]\nfoo = "/x"\n', "not a role"),
                       ('[topics]\nimu = "noslash"\n', "must start with"),
                       ("[topics\n", "cannot read"),
                       ('[other]\na = 1\n', "unknown table"),
                       ('[types]\n"Foo" = "x.msg"\n', "pkg/msg/Type"),
                       ('[topics]\njoint_states = ""\n', "cannot be disabled"),
                       ('[topics]\nimu = "/joint_states"\n',
                        "/joint_states is given to both joint_states and imu")):
        toml.write_text(bad)
        with pytest.raises(MappingError, match=match):
            TopicMapping.from_toml(toml)
    with pytest.raises(MappingError, match="not found"):
        TopicMapping.from_toml(tmp_path / "absent.toml")


def _custom_store() -> object:
    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg(CUSTOM_MSG, CUSTOM))
    return store


def _write_custom(path: Path, n: int, embed: bool, schema: bool = True) -> np.ndarray:
    store = _custom_store()
    names = [f"leg{i}_{k}" for i in range(1, 7) for k in ("hip_yaw", "hip_pitch", "knee_pitch",
                                                           "knee_roll", "ankle_pitch",
                                                           "ankle_roll")]
    pos = np.random.default_rng(0).normal(scale=0.2, size=(n, 36))
    with path.open("wb") as f:
        w = Writer(f, compression=CompressionType.NONE)
        w.start("ros2", "test")
        sid = 0
        if schema:  # without embed: the schema names the type but carries no definition
            msgdef, _ = store.generate_msgdef(CUSTOM, ros_version=2)  # type: ignore[attr-defined]
            sid = w.register_schema(CUSTOM, "ros2msg", msgdef.encode() if embed else b"")
        cid = w.register_channel("/joint_states", "cdr", sid)
        t = store.types  # type: ignore[attr-defined]
        for i in range(n):
            msg = t[CUSTOM](
                header=t["std_msgs/msg/Header"](
                    stamp=t["builtin_interfaces/msg/Time"](sec=10 + i, nanosec=0), frame_id=""),
                name=names, position=pos[i], velocity=pos[i], effort=pos[i],
                motor_temperature_c=40)
            w.add_message(cid, log_time=(10 + i) * 10**9,
                          data=bytes(store.serialize_cdr(msg, CUSTOM)),  # type: ignore[attr-defined]
                          publish_time=0, sequence=i)
        w.finish()
    return pos


def test_custom_type_with_embedded_definition(tmp_path: Path) -> None:
    pos = _write_custom(tmp_path / "c.mcap", 20, embed=True)
    tel = ingest(tmp_path / "c.mcap")
    np.testing.assert_array_equal(tel.q, pos)
    assert tel.metadata.fast_decoded == 0  # custom type: general deserialiser


def test_custom_type_without_definition_needs_msg_file(tmp_path: Path) -> None:
    pos = _write_custom(tmp_path / "c.mcap", 20, embed=False)
    with pytest.raises(MessageDefinitionError, match=r"c\.mcap.*/joint_states.*\[types\]"):
        ingest(tmp_path / "c.mcap")
    (tmp_path / "JointTelemetry.msg").write_text(CUSTOM_MSG)
    toml = tmp_path / "m.toml"
    toml.write_text(f'[types]\n"{CUSTOM}" = "JointTelemetry.msg"\n')
    tel = ingest(tmp_path / "c.mcap", TopicMapping.from_toml(toml))
    np.testing.assert_array_equal(tel.q, pos)
    broken = tmp_path / "Broken.msg"
    broken.write_text("float64[ position\n")
    bad = TopicMapping().with_overrides(msg_files=[(CUSTOM, broken)])
    with pytest.raises(MessageDefinitionError, match=r"Broken\.msg"):
        ingest(tmp_path / "c.mcap", bad)


def test_schemaless_channel_is_a_clear_error(tmp_path: Path) -> None:
    _write_custom(tmp_path / "c.mcap", 5, embed=False, schema=False)
    with pytest.raises(MessageDefinitionError, match="declares no message type"):
        ingest(tmp_path / "c.mcap")


def test_ros1_profile_mcap(tmp_path: Path, streams: SensorStreams) -> None:
    ts = typestore_for("ros1")
    js = streams.joint_states
    msgdef, _ = ts.generate_msgdef("sensor_msgs/msg/JointState")
    path = tmp_path / "r1.mcap"
    with path.open("wb") as f:
        w = Writer(f)
        w.start("ros1", "test")
        sid = w.register_schema("sensor_msgs/JointState", "ros1msg", msgdef.encode())
        cid = w.register_channel("/joint_states", "ros1", sid)
        t = ts.types
        for i in range(len(js)):
            sec, nsec = divmod(int(js.header_stamp_ns[i]), 10**9)
            msg = t["sensor_msgs/msg/JointState"](
                header=t["std_msgs/msg/Header"](
                    seq=i, stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
                    frame_id=""),
                name=list(js.names), position=js.position[i], velocity=js.velocity[i],
                effort=js.effort[i])
            w.add_message(cid, log_time=int(js.log_time_ns[i]),
                          data=bytes(ts.serialize_ros1(msg, "sensor_msgs/msg/JointState")),
                          publish_time=0, sequence=i)
        w.finish()
    tel = ingest(path)
    assert tel.metadata.format == "mcap (ros1 profile)"
    assert tel.metadata.fast_decoded == len(js)
    np.testing.assert_array_equal(tel.q, js.position)
    np.testing.assert_array_equal(tel.stamp_ns, js.header_stamp_ns)


def test_export_refuses_and_confines(tmp_path: Path, streams: SensorStreams) -> None:
    tel = ingest(write_log(streams, tmp_path / "x.mcap", "mcap"))
    with pytest.raises(ExportError, match="unknown output extension"):
        write_telemetry(tel, tmp_path / "out.xlsx")
    with pytest.raises(ExportError, match="does not exist"):
        write_telemetry(tel, tmp_path / "no" / "out.npz")
    (tmp_path / "dir.npz").mkdir()
    with pytest.raises(ExportError):
        write_telemetry(tel, tmp_path / "dir.npz", overwrite=True)
    out = write_telemetry(tel, tmp_path / "o.npz")
    assert out == [tmp_path / "o.npz"]
    with pytest.raises(ExportError, match="exists"):
        write_telemetry(tel, tmp_path / "o.npz")
    before = {p.name for p in tmp_path.iterdir()}
    assert not any(n.endswith(".tmp") for n in before)


@pytest.mark.parametrize(("table", "error"), [
    ('L1_HY = "leg9_hip_yaw"', r"\[joint_names\]: L1_HY = 'leg9_hip_yaw' is not a joint"),
    ('L1_HY = "leg1_hip_yaw"\nL1_HX = "leg1_hip_yaw"',
     r"\[joint_names\]: L1_HY and L1_HX are both mapped to leg1_hip_yaw"),
    ('leg1_hip_pitch = "leg1_hip_yaw"',
     r"\[joint_names\]: the log's leg1_hip_pitch would be read as both leg1_hip_yaw and "
     "leg1_hip_pitch"),
    ("L1_HY = 3", r"\[joint_names\] L1_HY must be the robot's joint name")])
def test_a_bad_joint_names_table_names_the_file_and_key(tmp_path: Path, streams: SensorStreams,
                                                        table: str, error: str) -> None:
    toml = tmp_path / "site.toml"
    toml.write_text(f"[joint_names]\n{table}\n")
    log = write_log(streams, tmp_path / "walk.mcap", "mcap")
    with pytest.raises(MappingError, match=rf"site\.toml: {error}"):
        ingest(log, TopicMapping.from_toml(toml))


def test_joint_names_table_relabels_the_log_s_names(tmp_path: Path,
                                                    streams: SensorStreams) -> None:
    """A log naming two joints otherwise: read under the robot's names, the same values."""
    from dataclasses import replace

    names = list(streams.joint_states.names)
    site = ["L1_HY", "L1_HP", *names[2:]]
    renamed = replace(streams, joint_states=replace(streams.joint_states, names=tuple(site)))
    log = write_log(renamed, tmp_path / "site.mcap", "mcap")
    toml = tmp_path / "site.toml"
    toml.write_text(f'[joint_names]\nL1_HY = "{names[0]}"\nL1_HP = "{names[1]}"\n')
    mapping = TopicMapping.from_toml(toml)
    tel = ingest(log, mapping)
    plain = ingest(write_log(streams, tmp_path / "walk.mcap", "mcap"))
    assert tel.joint_names == plain.joint_names
    assert np.array_equal(tel.q, plain.q) and np.array_equal(tel.effort, plain.effort)
    assert tel.metadata.joint_log_names == {names[0]: "L1_HY", names[1]: "L1_HP"}
