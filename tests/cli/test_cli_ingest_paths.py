"""``swaylab ingest`` aligns small logs in memory and streams large ones window by window:
both paths write the same table and the same metadata keys for one log."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import pipeline.ingest.stream as stream_mod
from tests.cli.conftest import Run


def test_streamed_and_in_memory_exports_agree(tmp_path: Path, run: Run, log: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    memory, streamed = tmp_path / "memory.parquet", tmp_path / "streamed.parquet"
    calls: list[int] = []
    real_stream = stream_mod._stream

    def spy(*args: object, **kwargs: object) -> object:
        calls.append(1)
        return real_stream(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(stream_mod, "_stream", spy)
    assert run("ingest", log, "-o", memory)[0] == 0
    assert calls == []  # a small log: aligned in memory
    monkeypatch.setattr(stream_mod, "IN_MEMORY_LOG_BYTES", 0)  # every log counts as large
    assert run("ingest", log, "-o", streamed, "--window-s", "0.5")[0] == 0
    assert calls == [1]
    a, b = pq.read_table(memory), pq.read_table(streamed)
    assert a.column_names == b.column_names and a.num_rows == b.num_rows == 100
    for name in a.column_names:
        np.testing.assert_allclose(a.column(name).to_numpy(), b.column(name).to_numpy(),
                                   rtol=0, atol=1e-12, err_msg=name)
    meta_a = json.loads(a.schema.metadata[b"swaylab.metadata"])
    meta_b = json.loads(b.schema.metadata[b"swaylab.metadata"])
    assert meta_a["message_counts"] == meta_b["message_counts"]
    assert json.loads(a.schema.metadata[b"swaylab.ranges"]) == json.loads(
        b.schema.metadata[b"swaylab.ranges"])
