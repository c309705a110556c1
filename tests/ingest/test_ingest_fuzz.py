"""Randomly damaged logs: ingest and inspect return, or raise one IngestError; nothing else.

Seeded byte flips and cuts in small logs of every format. Each case must finish quickly (no
hang) and never escape as a non-IngestError exception (which the CLI would show as an
internal error).
"""

from __future__ import annotations

import shutil
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

from pipeline.ingest import ingest
from pipeline.ingest.errors import IngestError
from pipeline.ingest.inspect import inspect_log
from pipeline.logio import write_log
from pipeline.logio.synthetic import synthetic_streams

FORMATS = [("mcap", ".mcap"), ("ros1", ".bag"), ("ros2", ""), ("ros2-mcap", "")]


def _storage(path: Path) -> Path:
    return path if path.is_file() else next(f for f in path.iterdir()
                                            if f.suffix in (".db3", ".mcap"))


@pytest.mark.parametrize(("fmt", "ext"), FORMATS)
def test_random_damage_never_escapes(tmp_path: Path, fmt: str, ext: str) -> None:
    streams = synthetic_streams(duration_s=0.5, rate_hz=50.0, imu_rate_hz=50.0, seed=9)
    clean = write_log(streams, tmp_path / f"clean{ext}", fmt, chunk_size=4096)
    original = _storage(clean).read_bytes()
    rng = np.random.default_rng(zlib.crc32(fmt.encode()))
    outcomes = {"ok": 0, "error": 0}
    for case in range(12):
        target = tmp_path / f"case{case}{ext}"
        if clean.is_dir():
            shutil.copytree(clean, target)
        else:
            shutil.copy(clean, target)
        data = bytearray(original)
        if case % 3 == 0:
            data = data[: int(rng.integers(1, len(data)))]
        else:
            for pos in rng.integers(0, len(data), size=int(rng.integers(1, 30))):
                data[pos] ^= int(rng.integers(1, 256))
        storage = _storage(target)
        storage.write_bytes(bytes(data))
        for fn in (ingest, inspect_log):
            start = time.monotonic()
            try:
                fn(target)
                outcomes["ok"] += 1
            except IngestError as err:
                assert "\n" not in str(err)
                outcomes["error"] += 1
            assert time.monotonic() - start < 10
    # the damage is noticed: each format's 12 cases (4 cuts among them) raise at least once,
    # while the undamaged control ingests cleanly
    assert outcomes["error"] >= 1, outcomes
    assert len(ingest(clean).t) > 0
