"""`estimate`, `run`, `batch` and `export` give the same numbers on a log of several windows.

The sample reference walk (61 s) is estimated in 20 s windows (three windows, each with its
30 s margins) by the four commands (``run`` by its stage runner, without the report
rendering; the others from the shell's entry point); every per-sample array,
move peak and sensor bias they write must be the same, and differ from a one-window estimate
(so the window length reached every command).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from pipeline.cli.main import main
from pipeline.estimate import estimate_log
from pipeline.job.run import MainJob, RunInputs
from pipeline.robot.model import default_robot

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
LOG = SAMPLES / "walk_reference.mcap"
WINDOW = ["--window-s", "20"]


@pytest.fixture(scope="module")
def outputs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("one_estimate")
    out = {"estimate": d / "est", "run": d / "run", "batch": d / "batch",
           "export": d / "walk_est.mcap"}
    assert main(["estimate", str(LOG), "-o", str(out["estimate"]), *WINDOW]) == 0
    # swaylab run's stage runner (its report rendering adds nothing to the numbers)
    doc = MainJob(RunInputs(reference=LOG, approaches=("reference",), capacity="none",
                            window_s=20.0), default_robot()).run().doc
    out["run"].mkdir()
    (out["run"] / "results.json").write_text(json.dumps(doc), encoding="utf-8")
    assert main(["batch", str(LOG), "-o", str(out["batch"]), "--workers", "1", *WINDOW]) == 0
    assert main(["export", str(LOG), "-o", str(out["export"]), *WINDOW]) == 0
    return out


def _npz(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def _export_arrays(path: Path) -> dict[str, np.ndarray]:
    got: dict[str, list[Any]] = {}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _s, channel, _m, msg in reader.iter_decoded_messages(
                topics=["/swaylab/max_torque_ratio", "/swaylab/joint_torque/measured",
                        "/swaylab/body_pose"], log_time_order=True):
            if channel.topic == "/swaylab/body_pose":
                p = msg.pose
                row = [p.position.x, p.position.y, p.position.z, p.orientation.x,
                       p.orientation.y, p.orientation.z, p.orientation.w]
            else:
                row = list(msg.data if channel.topic.endswith("ratio") else msg.effort)
            got.setdefault(channel.topic, []).append(row)
    return {k: np.array(v, dtype=float) for k, v in got.items()}


def test_four_commands_agree(outputs: dict[str, Path]) -> None:
    est = _npz(outputs["estimate"] / "estimate.npz")
    moves = json.loads((outputs["estimate"] / "estimate.json").read_text())["moves"]
    assert len(moves) > 20

    # batch: the same estimate files, and its row's peaks are those of the estimate's moves
    (batch_npz,) = (outputs["batch"] / "logs").glob("*/estimate/estimate.npz")
    batch = _npz(batch_npz)
    for name in ("t", "base_pose", "forces", "tau", "max_tau_ratio", "tau_measured",
                 "max_tau_ratio_measured", "effort_bias", "in_contact"):
        np.testing.assert_array_equal(batch[name], est[name], err_msg=name)
    row = json.loads((batch_npz.parents[1] / "row.json").read_text())
    assert row["peak_tau_ratio"] == max(m["peak_tau_ratio"] for m in moves)
    assert row["peak_tau_ratio_measured"] == max(m["peak_tau_ratio_measured"] for m in moves)

    # export: every estimate sample's numbers as messages
    exp = _export_arrays(outputs["export"])
    both = exp["/swaylab/max_torque_ratio"]
    np.testing.assert_array_equal(both[:, 0], est["max_tau_ratio"])
    np.testing.assert_array_equal(both[:, 1], est["max_tau_ratio_measured"])
    np.testing.assert_array_equal(exp["/swaylab/joint_torque/measured"], est["tau_measured"])
    np.testing.assert_array_equal(exp["/swaylab/body_pose"], est["base_pose"])

    # run: the walk's moves, peaks and sensor biases in results.json
    walk = json.loads((outputs["run"] / "results.json").read_text())["reference"]
    assert walk["estimate"]["n_samples"] == len(est["t"])
    assert [(m["kind"], m["leg"], m["step"]) for m in walk["moves"]] == [
        (m["kind"], m["leg"] or None, m["step"]) for m in moves]  # a shift has no leg
    for got, want in zip(walk["moves"], moves, strict=True):
        assert got["estimated_peak"] == want["peak_tau_ratio"]
        assert got["measured_peak"] == want["peak_tau_ratio_measured"]
    np.testing.assert_array_equal(np.array(walk["sensors"]["bias_nm"], float),
                                  est["effort_bias"])


def test_the_window_reached_every_command(outputs: dict[str, Path]) -> None:
    """A one-window estimate of the same log differs (odometry re-anchored, sensors and IMU
    per window), so the agreement above is that of the 20 s windows."""
    one = estimate_log(LOG, default_robot())
    est = _npz(outputs["estimate"] / "estimate.npz")
    assert not np.array_equal(np.asarray(one.base_pose), est["base_pose"])
    w6 = default_robot().weight_n / 6
    assert np.nanmax(np.abs(np.asarray(one.forces) - est["forces"])) < 0.002 * w6


@pytest.mark.parametrize("command", ["estimate", "run", "batch", "export"])
@pytest.mark.parametrize("value", ["0", "-5", "nan", "inf", "ten"])
def test_a_bad_window_is_a_usage_error(command: str, value: str, tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    argv = {"estimate": ["estimate", str(LOG)], "run": ["run", "--reference", str(LOG)],
            "batch": ["batch", str(LOG)], "export": ["export", str(LOG)]}[command]
    out = tmp_path / ("o.mcap" if command == "export" else "o")
    assert main([*argv, "-o", str(out), "--window-s", value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--window-s" in err[0] and value in err[0]
    assert not out.exists()
