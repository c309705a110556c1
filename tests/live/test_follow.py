"""Following a growing MCAP file: whole records only, unfinished ones waited for, files
replaced under the watcher named; checked against the ``mcap`` library's own reader."""

from __future__ import annotations

import os
from io import BytesIO
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from pipeline.live.errors import LogReplacedError, NotFollowableError
from pipeline.live.follow import (
    LogFollower,
    McapFollower,
    NewRecords,
    bag_storage_files,
    complete_prefix,
    newest_log,
)


def _mcap_bytes(n_msgs: int = 60, per_chunk: int = 10) -> tuple[bytes, list[int]]:
    """An MCAP (zstd chunks of ``per_chunk`` messages) and the byte offsets at which each
    chunk had been flushed."""
    buf = BytesIO()
    w = Writer(buf, chunk_size=1 << 30, compression=CompressionType.ZSTD)
    w.start(profile="", library="test")
    sid = w.register_schema("test/msg/Blob", "ros2msg", b"uint8[] data")
    cid = w.register_channel("/blob", "cdr", sid)
    marks = []
    for i in range(n_msgs):
        w.add_message(cid, log_time=1000 + i, data=bytes([i % 251]) * (50 + i),
                      publish_time=1000 + i, sequence=i)
        if (i + 1) % per_chunk == 0:
            w.flush()
            marks.append(buf.tell())
    w.finish()
    return buf.getvalue(), marks


def _library_messages(data: bytes) -> list[tuple[int, bytes]]:
    reader = make_reader(BytesIO(data))
    return [(m.log_time, bytes(m.data)) for _, _, m in reader.iter_messages()]


def _grow(path: Path, data: bytes, cuts: list[int]) -> tuple[NewRecords, list[int]]:
    """Append ``data`` to ``path`` up to each cut in turn, polling after each; the records
    and the message count seen after each poll."""
    path.write_bytes(b"")
    fol = McapFollower(path)
    got = NewRecords()
    counts = []
    written = 0
    for cut in [*cuts, len(data)]:
        with path.open("ab") as fh:
            fh.write(data[written:cut])
        written = cut
        got.extend(fol.poll())
        counts.append(len(got.messages))
    assert fol.finished and fol.consumed == len(data)
    return got, counts


def test_every_message_once_whatever_the_cuts(tmp_path: Path) -> None:
    data, marks = _mcap_bytes()
    want = _library_messages(data)
    # cut inside the magic, inside record headers, mid-chunk, at chunk ends
    cuts = sorted({3, 9, 12, 20, *(m - 7 for m in marks), *marks, *(m + 5 for m in marks),
                   len(data) - 3})
    got, _ = _grow(tmp_path / "log.mcap", data, cuts)
    assert [(m.log_time, bytes(m.data)) for m in got.messages] == want
    assert [c.topic for c in got.channels][:1] == ["/blob"]


def test_unfinished_chunk_is_waited_for(tmp_path: Path) -> None:
    """Half of the second chunk on disk: only the first chunk's messages; the rest once the
    chunk is complete."""
    data, marks = _mcap_bytes()
    half = (marks[0] + marks[1]) // 2
    _, counts = _grow(tmp_path / "log.mcap", data, [marks[0], half, marks[1]])
    assert counts[:3] == [10, 10, 20]
    assert counts[-1] == 60


def test_framing_stops_at_a_cut_record() -> None:
    data, marks = _mcap_bytes()
    n, done = complete_prefix(data[8:marks[1] - 1])
    assert not done and n < marks[1] - 8
    n, done = complete_prefix(data[8:])
    assert done and n == len(data) - 8


def test_replaced_or_shrunk_file_is_named(tmp_path: Path) -> None:
    data, marks = _mcap_bytes()
    path = tmp_path / "log.mcap"
    path.write_bytes(data[:marks[1]])
    fol = McapFollower(path)
    assert len(fol.poll().messages) == 20
    other = tmp_path / "other.mcap"
    other.write_bytes(data[:marks[2]])
    os.replace(other, path)
    with pytest.raises(LogReplacedError, match="replaced by another file"):
        fol.poll()
    fol = McapFollower(path)
    fol.poll()
    with path.open("r+b") as fh:
        fh.truncate(marks[0])
    with pytest.raises(LogReplacedError, match="shrank"):
        fol.poll()


def test_not_mcap_and_sqlite_bag_refused(tmp_path: Path) -> None:
    path = tmp_path / "log.mcap"
    path.write_bytes(b"#ROSBAG V2.0\n" + bytes(20))
    with pytest.raises(NotFollowableError, match="not an MCAP file"):
        McapFollower(path).poll()
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n", encoding="utf-8")
    with pytest.raises(NotFollowableError, match="sqlite3"):
        LogFollower(bag)


def test_bag_storage_in_split_order_and_newest_log(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    for name in ("bag_10.mcap", "bag_9.mcap", "bag_0.mcap"):
        (bag / name).write_bytes(b"")
    assert [p.name for p in bag_storage_files(bag)] == ["bag_0.mcap", "bag_9.mcap",
                                                        "bag_10.mcap"]
    a = tmp_path / "a.mcap"
    a.write_bytes(b"")
    os.utime(a, (1e9, 1e9))
    for p in bag.iterdir():
        os.utime(p, (2e9, 2e9))
    assert newest_log(tmp_path) == bag
    b = tmp_path / "b.mcap"
    b.write_bytes(b"")
    os.utime(b, (3e9, 3e9))
    assert newest_log(tmp_path) == b


def test_bag_splits_followed_in_order(tmp_path: Path) -> None:
    """A ROS 2 bag directory (no metadata.yaml): its storage files one after the other; the
    log is finished once the last one's footer is read and no later split exists."""
    data, _ = _mcap_bytes()
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "bag_0.mcap").write_bytes(data)
    fol = LogFollower(bag)
    first = fol.poll()
    assert len(first.messages) == 60 and fol.finished
    (bag / "bag_1.mcap").write_bytes(data[: len(data) // 2])
    assert not fol.finished
    second = fol.poll()
    assert not fol.finished and 0 < len(second.messages) < 60
    with (bag / "bag_1.mcap").open("ab") as fh:
        fh.write(data[len(data) // 2:])
    rest = fol.poll()
    assert fol.finished
    assert len(second.messages) + len(rest.messages) == 60
    assert [(p.name, n) for p, n in ((f.path, f.consumed) for f in fol.followers)] == [
        ("bag_0.mcap", len(data)), ("bag_1.mcap", len(data))]
