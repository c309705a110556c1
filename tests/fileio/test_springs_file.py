"""The springs file (docs/formats.md): read, write, round trip, errors naming leg and key."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pipeline.fileio.errors import SpringsFileError
from pipeline.fileio.springs_file import read_springs_file, springs_file_text
from pipeline.statics.springs import Springs

DESIGN_EXAMPLE = """
model = "linear"
[leg1]
k_xx = 27450.0
k_yy = 27450.0
k_zz = 39200.0
k_zz_sigma = 310.0
unknown_key = "ignored"
[leg2]
k_zz = 40000
[fit]
mode = "laser"
"""


def test_design_example_reads(tmp_path: Path) -> None:
    p = tmp_path / "s.toml"
    p.write_text(DESIGN_EXAMPLE)
    sf = read_springs_file(p, 2)
    assert sf.springs.k_zz_n_per_m.tolist() == [39200.0, 40000.0]
    assert sf.springs.k_xx_n_per_m.tolist() == [27450.0, 40000.0]  # missing = k_zz
    assert sf.springs.model == "linear"
    assert "k_zz" not in sf.sigma  # leg2 gives no sigma: not a per-leg array
    assert sf.fit == {"mode": "laser"}


def test_round_trip_two_stage_with_sigma_and_fit(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    k = rng.uniform(3e4, 5e4, (3, 6))
    springs = Springs.create(6, k[0], k[1], k[2], k_zz2=k[2] * 5, f_break_n=4903.0)
    sigma = {"k_zz": rng.uniform(100, 300, 6)}
    fit = {"mode": "laser", "correlation": np.eye(2), "note": None, "rank": np.int64(6)}
    p = tmp_path / "s.toml"
    p.write_text(springs_file_text(springs, sigma=sigma, fit=fit, comment="fitted\nby test"))
    first, *rest = p.read_text().splitlines(keepends=True)
    assert first.startswith("# swaylab-output: springs ") and "".join(rest).startswith(
        "# fitted\n# by test\n")  # the output marker, then the comment
    sf = read_springs_file(p, 6)
    for a in ("k_xx_n_per_m", "k_yy_n_per_m", "k_zz_n_per_m", "k_zz2_n_per_m", "f_break_n"):
        np.testing.assert_array_equal(getattr(sf.springs, a), getattr(springs, a))
    np.testing.assert_array_equal(sf.sigma["k_zz"], sigma["k_zz"])
    assert sf.fit["correlation"] == [[1.0, 0.0], [0.0, 1.0]] and sf.fit["rank"] == 6
    assert sf.springs.model == "two_stage"


@pytest.mark.parametrize(("text", "match"), [
    ("[leg1]\nk_zz = 1.0\n", r"\[leg2\] is missing"),
    ("[leg1]\nk_zz = 1.0\n[leg2]\nk_xx = 5.0\n", r"\[leg2\] has no k_zz"),
    ("[leg1]\nk_zz = 1.0\n[leg2]\nk_zz = -5.0\n", r"\[leg2\] k_zz is -5.0"),
    ("[leg1]\nk_zz = 1.0\n[leg2]\nk_zz = 'x'\n", r"\[leg2\] k_zz must be a number"),
    ("model = 'cubic'\n[leg1]\nk_zz = 1.0\n", "model = 'cubic'"),
    ("model = 'two_stage'\n[leg1]\nk_zz = 1.0\n[leg2]\nk_zz = 1.0\n", "needs k_zz2"),
    ("[leg1\n", "not valid TOML"),
])
def test_errors_name_leg_and_key(tmp_path: Path, text: str, match: str) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(SpringsFileError, match=match):
        read_springs_file(p, 2)


def test_json_alias_and_truth_json(tmp_path: Path) -> None:
    p = tmp_path / "s.json"
    p.write_text(json.dumps({"springs": {"model": "linear", "k_zz": [1e4, 2e4]}}))
    sf = read_springs_file(p, 2)
    assert sf.springs.k_zz_n_per_m.tolist() == [1e4, 2e4]
    with pytest.raises(SpringsFileError, match="cannot read"):
        read_springs_file(tmp_path / "missing.toml", 2)
    with pytest.raises(SpringsFileError, match="is a directory"):
        read_springs_file(tmp_path, 2)
