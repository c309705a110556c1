"""The raw half of the export on third-party logs (no /joint_states, so no estimate): every
message of a ROS 1 profile MCAP, unusual CDR types and rosbag2 directories is carried into the
export as CDR that the mcap ROS 2 decoder reads, with the same values as the source."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros1.decoder import DecoderFactory as Ros1DecoderFactory

from pipeline.export.raw import read_raw
from pipeline.export.write import write_mcap

from .conftest import read_ros2

EXTERNAL = Path(__file__).resolve().parents[3] / "shared" / "external_logs"
pytestmark = pytest.mark.skipif(not EXTERNAL.is_dir(),
                                reason="no ../shared/external_logs beside the project")


def _export_raw(log: Path, out: Path) -> int:
    raw = read_raw(log)
    write_mcap(out, raw.topics, schema_encoding=raw.schema_encoding)
    return sum(len(t.payloads) for t in raw.topics)


def test_ros1_profile_mcap_becomes_cdr_with_same_values(tmp_path: Path) -> None:
    log = EXTERNAL / "mcap_crate" / "compressed.mcap"
    out = tmp_path / "out.mcap"
    assert _export_raw(log, out) == 826
    with log.open("rb") as f:
        reader = make_reader(f, decoder_factories=[Ros1DecoderFactory()])
        src = [(m.log_time, msg) for _s, _c, m, msg in reader.iter_decoded_messages(["/tf"])]
    got = [(m.log_time_ns, m.ros_msg) for m in read_ros2(out, topics=["/tf"])]
    assert [t for t, _ in got] == [t for t, _ in src]
    xs_src = [tr.transform.translation.x for _, m in src for tr in m.transforms]
    xs_got = [tr.transform.translation.x for _, m in got for tr in m.transforms]
    np.testing.assert_array_equal(xs_got, xs_src)
    frames = [tr.child_frame_id for _, m in got for tr in m.transforms]
    assert frames == [tr.child_frame_id for _, m in src for tr in m.transforms]


@pytest.mark.parametrize("name", ["cdr_test_mcap", "cdr_test_sqlite", "talker_mcap"])
def test_rosbag2_directories_are_copied_whole(tmp_path: Path, name: str) -> None:
    out = tmp_path / "out.mcap"
    n = _export_raw(EXTERNAL / "rosbag2" / name, out)
    decoded = list(read_ros2(out))
    assert n > 0 and len(decoded) == n
    if name.startswith("cdr_test"):
        arrays = [m.ros_msg for m in decoded if m.topic == "/array_topic"]
        assert len(arrays) == 4 and len(arrays[0].bool_values) == 3
