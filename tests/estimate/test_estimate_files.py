"""Round trips of the estimate files through their real formats (npz, Parquet, CSV, JSON)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.errors import OutputError
from pipeline.estimate import read_estimate, write_estimate
from pipeline.estimate.files import ARRAYS, MOVES_COLUMNS
from tests.estimate.conftest import Case


@pytest.fixture(scope="module")
def written(sample_reference: Case, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("est") / "walk"
    write_estimate(sample_reference.est, out)
    return out


def test_read_back_equals_written(sample_reference: Case, written: Path) -> None:
    est, back = sample_reference.est, read_estimate(written)
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(back, name), getattr(est, name), err_msg=name)
    assert back.joint_names == est.joint_names
    assert back.moves == est.moves
    assert len(back.steps) == len(est.steps)
    for a, b in zip(back.steps, est.steps, strict=True):
        assert (a.step, a.leg, a.t_start, a.t_end, a.critical_joint) == (
            b.step, b.leg, b.t_start, b.t_end, b.critical_joint)
        np.testing.assert_array_equal(a.base_pose_at_lift, b.base_pose_at_lift)
        np.testing.assert_array_equal(a.plant_contact_world_m, b.plant_contact_world_m)
    np.testing.assert_array_equal(back.springs.k_zz_n_per_m, est.springs.k_zz_n_per_m)
    assert back.to_dict() == est.to_dict()


def test_npz_holds_the_truth_sidecar_names(written: Path, sample_reference: Case) -> None:
    with np.load(written / "estimate.npz", allow_pickle=False) as z:
        for name, arr in sample_reference.truth.items():
            assert z[name].shape == arr.shape, name
        for name in ("tau_measured", "tau_ratio_measured", "effort_bias", "valid"):
            assert name in z.files


def test_moves_csv_columns_and_rows(written: Path, sample_reference: Case) -> None:
    with (written / "moves.csv").open(encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == MOVES_COLUMNS == (
        "index", "kind", "leg", "step", "t_start", "t_end", "peak_tau_ratio", "critical_joint",
        "peak_tau_ratio_measured")
    table = pd.read_csv(written / "moves.csv")
    est = sample_reference.est
    assert len(table) == len(est.moves)
    assert list(table["kind"]) == [m.kind for m in est.moves]
    np.testing.assert_array_equal(table["t_start"], [m.t_start for m in est.moves])
    # ratios are fractions on the t clock: the peak over the move's samples
    m = est.moves[3]
    rows_in = (est.t >= m.t_start) & (est.t <= m.t_end)
    assert table["peak_tau_ratio"][3] == pytest.approx(np.nanmax(est.max_tau_ratio[rows_in]))


def test_parquet_one_row_per_sample(written: Path, sample_reference: Case) -> None:
    est = sample_reference.est
    table = pd.read_parquet(written / "estimate.parquet")
    assert len(table) == len(est)
    np.testing.assert_array_equal(table["t"], est.t)
    np.testing.assert_array_equal(table["f3_z"], est.forces[:, 2, 2])
    np.testing.assert_array_equal(table["tau_ratio_measured__leg2_knee_pitch"],
                                  est.tau_ratio_measured[:, est.joint_names.index(
                                      "leg2_knee_pitch")])
    assert table["in_contact_6"].dtype == bool


def test_json_summary(written: Path, sample_reference: Case) -> None:
    meta = json.loads((written / "estimate.json").read_text(encoding="utf-8"))
    assert meta["springs_source"] == "given"
    assert meta["payload_kg"] == 0.0
    assert len(meta["effort_bias"]) == 36
    assert {"joint", "bias_nm", "sigma_nm"} <= set(meta["effort_bias"][0])
    assert meta["flagged_sensors"] == []
    assert any("IMU clock" in w for w in meta["warnings"])  # ingest's data-quality warnings
    assert meta["swaylab_version"] and meta["ingest"]["format"].startswith("mcap")


def test_existing_output_refused_then_replaced(sample_reference: Case, tmp_path: Path) -> None:
    out = tmp_path / "walk"
    write_estimate(sample_reference.est, out)
    with pytest.raises(OutputError, match="--overwrite"):
        write_estimate(sample_reference.est, out)
    write_estimate(sample_reference.est, out, overwrite=True)
    other = tmp_path / "mine"
    other.mkdir()
    (other / "notes.txt").write_text("keep")
    with pytest.raises(OutputError, match="did not make"):
        write_estimate(sample_reference.est, other, overwrite=True)
    assert (other / "notes.txt").read_text() == "keep"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine", "walk"]
