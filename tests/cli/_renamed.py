"""Copies of an MCAP log under other names, written with the ``mcap`` writer and rosbags' CDR
serialiser (not swaylab's writers), for the tests of logs whose names differ."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import Writer
from rosbags.typesys import Stores, get_typestore

from pipeline.robot.names import default_joint_names

KINDS = {"hip_yaw": "HY", "hip_pitch": "HP", "knee_pitch": "KP", "knee_roll": "KR",
         "ankle_pitch": "AP", "ankle_roll": "AR"}


def site_joint_name(robot_name: str) -> str:
    """``leg1_hip_yaw`` -> ``L1_HY``: the names of an imagined site's driver."""
    leg, kind = robot_name.split("_", 1)
    return f"L{leg.removeprefix('leg')}_{KINDS[kind]}"


ONE_CHUNK_BYTES = 1 << 30
"""Every message in one chunk: the renamed copy and the unrenamed one (whose messages differ
in size) are then read in the same batches, as the streaming ingest's clock model is refitted
batch by batch."""

SITE_NAMES = {n: site_joint_name(n) for n in default_joint_names()}
"""Robot joint -> the site's name for it."""


def rewrite_mcap(src: Path, dst: Path, *, topics: Mapping[str, str] | None = None,
                 joints: Mapping[str, str] | None = None,
                 copies: Mapping[str, str] | None = None) -> Path:
    """Copy the MCAP ``src`` to ``dst`` with topics renamed (``topics``: old -> new), the
    names of every ``sensor_msgs/msg/JointState`` message renamed (``joints``: old -> new) and
    a second copy of some topics' messages (``copies``: old -> the copy's topic); every other
    byte of each message, and every log and publish time, is kept."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    topics, joints, copies = dict(topics or {}), dict(joints or {}), dict(copies or {})
    with open(src, "rb") as fin, open(dst, "wb") as fout:
        reader = make_reader(fin)
        header = reader.get_header()
        writer = Writer(fout, chunk_size=ONE_CHUNK_BYTES)
        writer.start(profile=header.profile, library="swaylab tests")
        schema_ids: dict[int, int] = {}
        channel_ids: dict[int, int] = {}
        copy_ids: dict[int, int] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if schema is not None and schema.id not in schema_ids:
                schema_ids[schema.id] = writer.register_schema(schema.name, schema.encoding,
                                                               schema.data)
            if channel.id not in channel_ids:
                channel_ids[channel.id] = writer.register_channel(
                    topics.get(channel.topic, channel.topic), channel.message_encoding,
                    schema_ids.get(channel.schema_id, 0), dict(channel.metadata))
                if channel.topic in copies:
                    copy_ids[channel.id] = writer.register_channel(
                        copies[channel.topic], channel.message_encoding,
                        schema_ids.get(channel.schema_id, 0), dict(channel.metadata))
            data = message.data
            if joints and schema is not None and schema.name == "sensor_msgs/msg/JointState":
                msg = store.deserialize_cdr(data, schema.name)
                msg.name = [joints.get(n, n) for n in msg.name]
                data = bytes(store.serialize_cdr(msg, schema.name))
            for cid in (channel_ids[channel.id], copy_ids.get(channel.id)):
                if cid is not None:
                    writer.add_message(cid, message.log_time, data, message.publish_time,
                                       message.sequence)
        writer.finish()
    return dst
