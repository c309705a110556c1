"""``swaylab estimate``: outputs, options, and bad input as one stderr line with exit 1/2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pipeline.cli.main import main

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
LOG = str(SAMPLES / "walk_reference.mcap")


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, list[str]]:
    rc = main(["estimate", *argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err.strip().splitlines()


def _springs_toml(path: Path, legs: dict[int, dict[str, float]]) -> Path:
    lines = ['model = "linear"']
    for leg, table in legs.items():
        lines.append(f"[leg{leg}]")
        lines += [f"{k} = {v}" for k, v in table.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_estimate_writes_the_four_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                        ) -> None:
    springs = _springs_toml(tmp_path / "springs.toml",
                            {leg: {"k_zz": 40000.0} for leg in range(1, 7)})
    rc, out, _ = _run(capsys, LOG, "-o", str(tmp_path / "est"), "--springs", str(springs),
                      "--payload", "120", "--payload-xyz", "0.1,0,-0.15")
    assert rc == 0
    names = sorted(p.name for p in (tmp_path / "est").iterdir() if not p.name.startswith("."))
    assert names == ["estimate.json", "estimate.npz", "estimate.parquet", "footfalls.csv",
                     "moves.csv", "slips.csv"]
    meta = json.loads((tmp_path / "est" / "estimate.json").read_text())
    assert meta["springs_source"] == str(springs) and meta["payload_kg"] == 120.0
    assert meta["payload_xyz_m"] == [0.1, 0.0, -0.15]
    assert meta["springs"]["k_xx"] == [40000.0] * 6  # missing k_xx = k_zz (docs/formats.md)
    assert "moves: 32 (8 steps)" in out


def test_default_springs_are_said(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = _run(capsys, LOG, "-o", str(tmp_path / "est"), "--imu", "")
    assert rc == 0 and "default 4 kgf/mm" in out and "kinematics only" in out
    meta = json.loads((tmp_path / "est" / "estimate.json").read_text())
    assert meta["springs_source"] == "default 4 kgf/mm"
    assert meta["attitude_source"] == "kinematics only"
    assert any("no IMU" in w for w in meta["warnings"])


@pytest.mark.parametrize(("legs", "words"), [
    ({leg: {"k_zz": 40000.0} for leg in (1, 2, 4, 5, 6)}, ("leg3", "missing")),
    ({**{leg: {"k_zz": 40000.0} for leg in range(1, 7)}, 2: {"k_zz": -5.0}}, ("leg2", "k_zz")),
    ({**{leg: {"k_zz": 40000.0} for leg in range(1, 7)}, 5: {"k_zz": 4e4, "k_xx": 0.0}},
     ("leg5", "k_xx")),
])
def test_bad_springs_file_names_leg_and_key(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                            legs: dict[int, dict[str, float]],
                                            words: tuple[str, str]) -> None:
    springs = _springs_toml(tmp_path / "bad.toml", legs)
    rc, _, err = _run(capsys, LOG, "-o", str(tmp_path / "est"), "--springs", str(springs))
    assert rc == 1 and len(err) == 1
    assert all(w in err[0] for w in words), err[0]
    assert not (tmp_path / "est").exists()


def test_usage_errors_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, _, err = _run(capsys, LOG, "-o", str(tmp_path / "e"), "--payload-xyz", "1,2")
    assert rc == 2 and len(err) == 1 and "X,Y,Z" in err[0]
    assert main(["estimate", LOG]) == 2  # argparse: -o is required


def test_missing_log_and_refused_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                        ) -> None:
    rc, _, err = _run(capsys, str(tmp_path / "nope.mcap"), "-o", str(tmp_path / "e"))
    assert rc == 1 and len(err) == 1 and "nope.mcap" in err[0]
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "x.txt").write_text("mine")
    rc, _, err = _run(capsys, LOG, "-o", str(tmp_path / "taken"), "--overwrite")
    assert rc == 1 and len(err) == 1 and "did not make" in err[0]


def test_help_has_examples(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["estimate", "--help"]) == 0
    out = capsys.readouterr().out
    assert "examples:" in out and "--springs" in out and "--payload-xyz" in out


def test_log_of_another_robot_names_missing_joints(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    from pipeline.logio import write_log
    from pipeline.logio.synthetic import synthetic_streams
    from pipeline.robot.names import default_joint_names

    names = tuple(n.replace("leg6_", "arm1_") for n in default_joint_names())
    log = write_log(synthetic_streams(duration_s=2.0, joint_names=names, ranges=False),
                    tmp_path / "other.mcap", "mcap")
    rc, _, err = _run(capsys, str(log), "-o", str(tmp_path / "est"))
    assert rc == 1 and len(err) == 1
    assert "leg6_hip_yaw" in err[0]
    assert not (tmp_path / "est").exists()


EXTERNAL = Path(__file__).resolve().parents[2].parent / "shared" / "external_logs"


@pytest.mark.skipif(not EXTERNAL.is_dir(), reason=f"third-party logs folder {EXTERNAL} is absent")
def test_a_log_without_joint_states_is_refused(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    """Real third-party files (not legged robots): one line naming the missing topic."""
    for log in (EXTERNAL / "mcap_crate" / "compressed.mcap", EXTERNAL / "rosbag2" / "talker_mcap"):
        rc, _, err = _run(capsys, str(log), "-o", str(tmp_path / "est"))
        assert rc == 1 and len(err) == 1, err
        assert "/joint_states" in err[0]
        assert not (tmp_path / "est").exists()
