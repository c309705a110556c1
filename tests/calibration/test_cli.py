"""``swaylab calibrate`` as users run it: the springs file every stage reads back, the report
directory, and refusals as one stderr line with nothing written."""

from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.cli.main import main
from pipeline.fileio.springs_file import read_springs_file
from tests.calibration.conftest import Run


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, list[str]]:
    rc = main(["calibrate", *argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err.strip().splitlines()


def test_console_script_writes_springs_and_report(sample_run: Run, tmp_path: Path) -> None:
    out, rep = tmp_path / "springs.toml", tmp_path / "report"
    proc = subprocess.run([sys.executable, "-m", "pipeline.cli.main", "calibrate",
                           str(sample_run.path), "-o", str(out), "--report", str(rep)],
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    assert "laser mode" in proc.stdout and "leg6: k_zz" in proc.stdout
    back = read_springs_file(out, 6)
    err = back.springs.k_zz_n_per_m / sample_run.springs.k_zz_n_per_m - 1
    assert np.abs(err).max() < 0.015
    assert back.fit["mode"] == "laser" and back.fit["identifiable"] is True
    assert np.all(back.sigma["k_zz"] > 0) and np.all(back.sigma["k_zz"] < 0.01 * 5e4)
    # the report: three figures, each as SVG + PNG with its data as CSV, and the JSON
    names = ("residuals_per_hold", "predicted_vs_measured", "constants")
    for name in names:
        assert (rep / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert ET.parse(rep / f"{name}.svg").getroot().tag.endswith("svg")
    cal = json.loads((rep / "calibration.json").read_text())
    table = pd.read_csv(rep / "constants.csv")
    np.testing.assert_allclose(table["k_zz_n_per_m"], back.springs.k_zz_n_per_m, rtol=1e-12)
    np.testing.assert_allclose(table["k_zz_sigma_n_per_m"], back.sigma["k_zz"], rtol=1e-12)
    resid = pd.read_csv(rep / "residuals_per_hold.csv")
    assert len(resid) == len(cal["residuals"]) and set(resid["hold"]) == set(range(28))
    np.testing.assert_allclose(resid["normalised"],
                               (resid["predicted"] - resid["measured"]) / resid["sigma"])


def test_existing_output_is_kept_without_overwrite(sample_run: Run, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "springs.toml"
    out.write_text("# mine\n")
    rc, _, err = _run(capsys, str(sample_run.path), "-o", str(out))
    assert rc == 1 and len(err) == 1 and "exists" in err[0] and "--overwrite" in err[0]
    assert out.read_text() == "# mine\n"


def test_a_five_corner_rig_is_one_line_and_no_output(sample_run: Run, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    rig = tmp_path / "rig.toml"
    rig.write_text("[corners]\n" + "".join(f"corner_{k} = [1.0, 0.0, -0.3]\n"
                                           for k in range(1, 6)))
    rc, _, err = _run(capsys, str(sample_run.path), "-o", str(tmp_path / "s.toml"),
                      "--rig", str(rig))
    assert rc == 1 and len(err) == 1 and "corner_6" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rig.toml"]


def test_unidentified_springs_are_refused_unless_allowed(symmetric_run: Run, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]
                                                         ) -> None:
    out, rep = tmp_path / "springs.toml", tmp_path / "why"
    rc, _, err = _run(capsys, str(symmetric_run.path), "-o", str(out), "--mode", "laser",
                      "--report", str(rep))
    assert rc == 1 and len(err) == 1
    assert "mean k_zz" in err[0] and "--allow-unidentified" in err[0]
    assert not out.exists()
    # the report still shows why: the flagged fit, marked as not identifiable
    assert json.loads((rep / "calibration.json").read_text())["identifiable"] is False
    rc, stdout, _ = _run(capsys, str(symmetric_run.path), "-o", str(out), "--mode", "laser",
                         "--allow-unidentified")
    assert rc == 0 and "not identified" in stdout
    assert read_springs_file(out, 6).fit["identifiable"] is False


def test_usage_errors_exit_2(sample_run: Run, tmp_path: Path,
                             capsys: pytest.CaptureFixture[str]) -> None:
    rc, _, err = _run(capsys, str(sample_run.path), "-o", str(tmp_path / "s.toml"),
                      "--payload", "-5")
    assert rc == 2 and len(err) == 1 and "--payload" in err[0]
    try:  # argparse's refusal: exit code 2 (returned, or raised as SystemExit)
        code = main(["calibrate", str(sample_run.path), "-o", "x.toml", "--mode", "sonar"])
    except SystemExit as info:
        code = int(info.code or 0)
    assert code == 2 and "--mode" in capsys.readouterr().err
    assert not (tmp_path / "s.toml").exists()


EXTERNAL = Path(__file__).resolve().parents[2].parent / "shared" / "external_logs"


@pytest.mark.skipif(not EXTERNAL.is_dir(), reason="third-party logs (../shared/external_logs) "
                                                  "are not on this machine")
def test_a_third_party_log_without_joint_states_is_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "springs.toml"
    rc, _, err = _run(capsys, str(EXTERNAL / "rosbag2" / "talker_mcap"), "-o", str(out))
    assert rc == 1 and len(err) == 1 and "joint" in err[0].lower()
    assert not out.exists()
