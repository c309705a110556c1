"""The estimate outputs of everything ``swaylab watch`` read, once it ends.

In: the log, the bytes of whole records read from each of its storage files (what the
follower consumed: :attr:`pipeline.live.follow.McapFollower.consumed`), whether the recorder
closed it (its footer read), the robot, mapping, springs and payload, and an
:class:`~pipeline.fileio.outputs.OutputDir` (built in a temporary sibling and renamed when
complete). Out: in it the files of ``swaylab estimate`` (``estimate.npz``,
``estimate.parquet``, ``moves.csv``, ``footfalls.csv``, ``estimate.json``).

The estimate is :func:`pipeline.estimate.windowed.estimate_log`, the one every command
runs, over the whole log as read: a log the recorder closed and that was read to its end is
estimated from its path, so the outputs equal ``swaylab estimate LOG``'s; a log still being
written (Ctrl-C, or a recorder that stopped without closing it) is estimated from a copy of
the bytes read, up to the last whole record (the ingest reads it as a log cut short, and says
so in the warnings), with the log's own path in the metadata. Either way the outputs hold
every sample read and nothing after it.
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path

from pipeline.estimate.container import Estimate
from pipeline.estimate.sources import TelemetryFile
from pipeline.estimate.windowed import TELEMETRY, discard_work, estimate_log
from pipeline.ingest.mapping import TopicMapping
from pipeline.robot.model import Robot
from pipeline.statics.springs import Springs

COPY_BLOCK_BYTES = 16 * 2**20


def copy_prefix(src: Path, dst: Path, n_bytes: int) -> None:
    """Copy the first ``n_bytes`` of ``src`` to ``dst`` (a new file)."""
    with src.open("rb") as fi, dst.open("xb") as fo:
        left = n_bytes
        while left > 0:
            block = fi.read(min(left, COPY_BLOCK_BYTES))
            if not block:
                break
            fo.write(block)
            left -= len(block)


def snapshot(log: Path, consumed: Sequence[tuple[Path, int]], into: Path) -> Path:
    """A copy of the bytes read of ``log`` inside ``into``: the file's prefix, or for a ROS 2
    bag directory a directory of its storage files' prefixes (no metadata.yaml)."""
    if not log.is_dir():
        dst = into / log.name
        copy_prefix(log, dst, consumed[0][1] if consumed else 0)
        return dst
    bag = into / log.name
    bag.mkdir()
    for path, n in consumed:
        copy_prefix(path, bag / path.name, n)
    return bag


def final_estimate(log: Path, consumed: Sequence[tuple[Path, int]], complete: bool,
                   robot: Robot, out_dir: Path, *, mapping: TopicMapping | None,
                   springs: Springs | None, springs_source: str | None,
                   payload_kg: float) -> Estimate:
    """Estimate everything read of ``log`` into the existing (temporary) ``out_dir``
    (module docstring); ``consumed``: (storage file, bytes of whole records read)."""
    try:
        if complete:
            return estimate_log(log, robot, out_dir=out_dir, mapping=mapping, springs=springs,
                                springs_source=springs_source, payload_kg=payload_kg)
        from pipeline.ingest.stream import stream_to_file

        work = out_dir / ".work"
        work.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix="swaylab-watch-"))
        try:
            snap = snapshot(log, consumed, tmp)
            res = stream_to_file(snap, work / TELEMETRY, mapping,
                                 joint_names=robot.joint_names)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        meta = res.metadata
        meta.source = str(log)
        meta.warnings = [w.replace(str(snap), str(log)) for w in meta.warnings]
        rows = TelemetryFile(work / TELEMETRY, robot.joint_names, meta)
        return estimate_log(rows, robot, out_dir=out_dir, work_dir=work, springs=springs,
                            springs_source=springs_source, payload_kg=payload_kg)
    finally:
        discard_work(out_dir)
