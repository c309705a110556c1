"""``swaylab run`` on a simulated 7 deg slope walk (brakes, level chassis) as the reference walk
and a simulated sag-compensating walk (``swaylab simulate --sag-compensation``, flat ground)
as the sway walk, with the true springs and the IMU's mounting in the springs file (what a
calibration gives). ``results.json`` and the report must say, per walk, the mode (brakes /
sag_compensating, with the chassis height range and tilt that decided it) and the ground
(the slope within 0.5 deg of the truth and its uphill heading; flat), and that the
prediction over the slope walk's footfalls assumes flat ground."""

from __future__ import annotations

import contextlib
import html
import io
import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pipeline.cli.main import main
from pipeline.fileio.springs_file import read_springs_file, springs_file_text
from pipeline.robot.model import default_robot

SLOPE_DEG = 7.0
SEED = "3"
"""One seed for both walks: the same true springs (one springs file per run)."""


def _simulate(path: Path, *extra: str) -> None:
    assert main(["simulate", "-o", str(path), "--steps", "2", "--seed", SEED,
                 "--joint-rate-hz", "20", "--imu-rate-hz", "20", *extra]) == 0


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    tmp = Path(tmp_path_factory.mktemp("terrain"))
    _simulate(tmp / "slope.mcap", "--slope-deg", str(SLOPE_DEG))
    _simulate(tmp / "comp.mcap", "--sag-compensation")
    sf = read_springs_file(tmp / "slope.truth.json", 6, robot=default_robot())
    springs = tmp / "springs.toml"  # the true springs with the IMU's mounting (simulated: 0)
    springs.write_text(springs_file_text(sf.springs, imu_mounting_rotvec_rad=np.zeros(3)),
                       encoding="utf-8")
    out = tmp / "out"
    with contextlib.redirect_stdout(io.StringIO()):
        code = main(["run", "--springs", str(springs), "--reference", str(tmp / "slope.mcap"),
                     "--sway", str(tmp / "comp.mcap"), "--approaches", "reference",
                     "--capacity", "none", "-o", str(out)])
    assert code == 0
    text = (out / "report.html").read_text(encoding="utf-8")
    return {"doc": json.loads((out / "results.json").read_text(encoding="utf-8")),
            "html": text, "text": html.unescape(re.sub(r"<svg.*?</svg>", "", text, flags=re.S)),
            "out": out}


def _mode_row(text: str, walk: str) -> str:
    """The report's mode-and-ground table row of the walk (one walk per log here)."""
    part = text.split(f"{walk.capitalize()} walk:")[1].split("Walking mode and ground")[1]
    row = re.search(r"<tr><td>1</td>(.*?)</tr>", part, flags=re.S)
    assert row is not None
    return re.sub(r"<[^>]+>", " ", row.group(1))


def test_slope_walk_ground_and_mode(run: dict[str, Any]) -> None:
    seg = run["doc"]["reference"]["segments"][0]
    ter, mode = seg["terrain"], seg["mode"]
    assert ter["ground"] == "slope" and ter["ground_option"] == "auto"
    slope = math.degrees(ter["slope_rad"])
    assert abs(slope - SLOPE_DEG) < 0.5
    assert abs(math.degrees(ter["uphill_heading_rad"])) < 2.0  # uphill out face 1, +x
    assert mode["mode"] == "brakes" and mode["max_dz_m"] > 5e-3  # sags ~11 mm per lift
    row = _mode_row(run["text"], "reference")
    assert "brakes" in row and "slope" in row and f"{slope:.1f}°" in row
    assert f"{1000 * mode['max_dz_m']:.2f}" in row
    note = run["doc"]["reference"]["prediction"]["ground_note"]
    assert note and "assumes flat ground" in note and f"{slope:.1f} deg" in note
    assert "the prediction assumes flat ground" in run["text"]


def test_sag_compensating_walk_mode_and_flat_ground(run: dict[str, Any]) -> None:
    seg = run["doc"]["sway"]["segments"][0]
    assert seg["mode"]["mode"] == "sag_compensating"
    assert seg["mode"]["max_dz_m"] < 1e-3 and seg["mode"]["max_tilt_rad"] < 1e-3
    assert seg["terrain"]["ground"] == "flat" and seg["terrain"]["uphill_heading_rad"] is None
    assert math.degrees(seg["terrain"]["slope_rad"]) < 0.1
    row = _mode_row(run["text"], "sway")
    assert "sag_compensating" in row and "flat" in row
    assert run["doc"]["sway"]["prediction"]["ground_note"] is None


def test_report_pdf_and_schema(run: dict[str, Any]) -> None:
    from reports.schema import load_results

    load_results(run["out"])  # the new keys validate
    assert (run["out"] / "report.pdf").read_bytes()[:5] == b"%PDF-"
