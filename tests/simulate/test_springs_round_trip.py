"""One springs file: what ``swaylab calibrate`` writes, ``swaylab simulate --springs`` reads.

The calibration run's fitted springs go through the TOML file into a new simulation, whose
truth sidecar must carry exactly those springs, and whose planted feet must carry the robot
on them (spring-mass statics: compression = force / stiffness). A two-stage file is read with
its model, and the older ``two-stage`` spelling is read as ``two_stage``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pipeline.cli.main import main
from pipeline.fileio.springs_file import read_springs_file, springs_file_text
from pipeline.robot.model import default_robot
from pipeline.simulate import read_truth
from pipeline.statics.springs import Springs

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"


def _simulate(springs_file: Path, out: Path) -> tuple[dict[str, object], object]:
    assert main(["simulate", "--springs", str(springs_file), "--steps", "1", "-o",
                 str(out)]) == 0
    truth, meta = read_truth(out)
    return meta, truth


def test_calibrate_then_simulate_with_its_springs(tmp_path: Path) -> None:
    toml = tmp_path / "springs.toml"
    assert main(["calibrate", str(SAMPLES / "calibration.mcap"), "-o", str(toml)]) == 0
    fitted = read_springs_file(toml, 6).springs
    meta, truth = _simulate(toml, tmp_path / "walk.mcap")
    got = meta["springs"]
    assert isinstance(got, dict) and got["model"] == "linear"
    for key, want in (("k_xx", fitted.k_xx_n_per_m), ("k_yy", fitted.k_yy_n_per_m),
                      ("k_zz", fitted.k_zz_n_per_m)):
        np.testing.assert_array_equal(np.array(got[key]), want)
    # the simulated feet carry the robot (sum of f_z = weight) on the springs read
    fz = np.asarray(truth.forces)[..., 2].sum(axis=1)  # type: ignore[attr-defined]
    np.testing.assert_allclose(fz, default_robot().weight_n, rtol=1e-6)


@pytest.mark.parametrize("spelling", ["two_stage", "two-stage"])
def test_two_stage_file_reaches_the_simulator(tmp_path: Path, spelling: str) -> None:
    text = springs_file_text(Springs.tweel(6)).replace('"two_stage"', f'"{spelling}"')
    assert f'model = "{spelling}"' in text
    toml = tmp_path / "tweel.toml"
    toml.write_text(text)
    meta, _truth = _simulate(toml, tmp_path / "walk.mcap")
    got = meta["springs"]
    assert isinstance(got, dict) and got["model"] == "two_stage"  # written one way only
    np.testing.assert_array_equal(np.array(got["k_zz2"]), Springs.tweel(6).k_zz2_n_per_m)
    side = json.loads((tmp_path / "walk.truth.json").read_text())
    assert side["springs"]["f_break_n"] == Springs.tweel(6).f_break_n.tolist()  # type: ignore[union-attr]
