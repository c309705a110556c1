"""The results table of a batch: rows -> ``results.parquet`` and ``results.csv``, atomically.

In: rows in their final order (:data:`pipeline.batch.rows.COLUMNS`). Out: the two files in the
output directory, each written under a temporary name and renamed (a partial table is never
left behind), and :func:`read_results` to load the Parquet file back as a DataFrame.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from pipeline.batch.rows import COLUMNS
from pipeline.fileio.outputs import atomic_file

PARQUET = "results.parquet"
CSV = "results.csv"


def results_frame(rows: Sequence[dict[str, Any]]) -> pd.DataFrame:
    """The rows as a DataFrame with the columns in :data:`COLUMNS` order."""
    return pd.DataFrame([{c: r[c] for c in COLUMNS} for r in rows], columns=list(COLUMNS))


def write_results(out_dir: Path, rows: Sequence[dict[str, Any]]) -> list[Path]:
    """Write ``results.parquet`` and ``results.csv`` into ``out_dir``; return their paths."""
    frame = results_frame(rows)
    parquet, csv = out_dir / PARQUET, out_dir / CSV
    with atomic_file(parquet) as tmp:
        frame.to_parquet(tmp, index=False)
    with atomic_file(csv) as tmp:
        frame.to_csv(tmp, index=False)
    return [parquet, csv]


def read_results(out_dir: Path) -> pd.DataFrame:
    """``results.parquet`` of ``out_dir`` back as a DataFrame."""
    return pd.read_parquet(out_dir / PARQUET)
