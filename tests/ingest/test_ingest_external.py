"""Third-party logs (../shared/external_logs): each reads, or fails with one clear IngestError.

None holds /joint_states, so ``ingest`` must raise an IngestError naming the file (listing the
topics found where it could read any), and ``inspect`` must list the topics or fail the same
way. No other exception, no hang (each call is timed).
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from pipeline.cli.main import main
from pipeline.ingest import ingest
from pipeline.ingest.errors import IngestError, MissingTopicError
from pipeline.ingest.inspect import inspect_log

EXTERNAL = Path(__file__).resolve().parents[2].parent / "shared" / "external_logs"
LOGS = sorted([*EXTERNAL.glob("mcap_crate/*.mcap"), *EXTERNAL.glob("rosbag2/*")]
              if EXTERNAL.is_dir() else [])
pytestmark = pytest.mark.skipif(not EXTERNAL.is_dir(),
                                reason=f"third-party logs folder {EXTERNAL} is absent")

READABLE_TOPICS = {
    "compressed.mcap": {"/diagnostics", "/tf"},
    "uncompressed.mcap": {"/diagnostics", "/tf"},
    "talker_mcap": {"/topic", "/rosout", "/parameter_events"},
    "talker_sqlite": {"/topic", "/rosout", "/parameter_events"},
    "cdr_test_mcap": {"/array_topic", "/test_topic"},
    "cdr_test_sqlite": {"/array_topic", "/test_topic"},
}


@pytest.mark.parametrize("path", LOGS, ids=lambda p: p.name)
def test_ingest_fails_clearly(path: Path) -> None:
    start = time.monotonic()
    with pytest.raises(IngestError) as info:
        ingest(path)
    assert time.monotonic() - start < 20
    text = str(info.value)
    assert str(path) in text and "\n" not in text
    if path.name in READABLE_TOPICS:
        assert isinstance(info.value, MissingTopicError)
        assert "no joint-state topic /joint_states" in text
        for topic in READABLE_TOPICS[path.name]:
            assert topic in text


@pytest.mark.parametrize("path", LOGS, ids=lambda p: p.name)
def test_inspect_lists_topics_or_problems(path: Path) -> None:
    info = inspect_log(path)
    found = {t["topic"] for t in info["topics"]}
    if path.name in READABLE_TOPICS:
        assert found == READABLE_TOPICS[path.name]
    else:
        assert info["problems"] or found
    assert info["missing"] == ["joint_states", "imu", "corner_heights", "tire_compression"]


def test_damaged_crate_files_report_problems() -> None:
    closed = inspect_log(EXTERNAL / "mcap_crate" / "chunk_not_closed.mcap")
    assert any("truncated" in p for p in closed["problems"])
    padded = inspect_log(EXTERNAL / "mcap_crate" / "zstd_chunk_with_padding.mcap")
    assert any("no Channel record" in p for p in padded["problems"])
    talker = inspect_log(EXTERNAL / "rosbag2" / "talker_sqlite")
    assert any("does not match the storage" in p for p in talker["problems"])


def test_wrong_type_mapped_as_joint_states(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    log = EXTERNAL / "rosbag2" / "talker_mcap"
    code = main(["ingest", str(log), "-o", str(tmp_path / "x.npz"), "--joint-states", "/topic"])
    assert code == 1
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "/topic" in err and "std_msgs/msg/String" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []
