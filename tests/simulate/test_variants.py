"""The sensor variants of issue 17: encoder zero offsets, joint-state and IMU gaps, and the
``swaylab simulate`` options that set them (12-bit encoders, noise scale, IMU mounting,
rates). A gap changes no other sample's instant (same seed, same clocks elsewhere)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from pipeline.cli.main import main
from pipeline.ingest import ingest
from pipeline.robot.model import Robot
from pipeline.simulate.config import SimulationConfig
from pipeline.simulate.errors import SimulationConfigError
from pipeline.simulate.run import Simulation, simulate
from pipeline.statics.springs import Springs
from tests.simulate._plans import tiny_plan


@pytest.fixture(scope="module")
def gapped(athlete: Robot, springs: Springs) -> Simulation:
    cfg = SimulationConfig(seed=3, joint_gaps_s=((4.0, 1.0),), imu_gaps_s=((6.0, 1.0),),
                           encoder_offset_deg=0.1)
    return simulate(athlete, tiny_plan(athlete), springs, cfg)


def test_gaps_drop_only_their_samples(gapped: Simulation, short_sim: Simulation) -> None:
    full, cut = short_sim.joint_clock, gapped.joint_clock
    nominal = np.round(full.t_s * 50.0) / 50.0  # the 50 Hz grid the samples jitter about
    inside = (nominal >= 4.0) & (nominal < 4.0 + 1.0)
    assert inside.sum() == 50 and len(cut) == len(full) - 50
    np.testing.assert_array_equal(cut.header_stamp_ns, full.header_stamp_ns[~inside])
    np.testing.assert_array_equal(gapped.truth.t, cut.header_stamp_ns * 1e-9)
    np.testing.assert_array_equal(gapped.truth.q, short_sim.truth.q[~inside])
    imu_in = (short_sim.imu_clock.t_s >= 6.0) & (short_sim.imu_clock.t_s < 7.0)
    assert imu_in.sum() == 100
    np.testing.assert_array_equal(gapped.imu_clock.header_stamp_ns,
                                  short_sim.imu_clock.header_stamp_ns[~imu_in])


def test_encoder_offsets_are_constant_and_recorded(gapped: Simulation, short_sim: Simulation
                                                   ) -> None:
    before = short_sim.joint_clock.t_s < 3.9  # the noise is drawn per logged sample: the
    n = int(before.sum())                     # same draws up to the gap
    diff = (gapped.streams.joint_states.position[:n]
            - short_sim.streams.joint_states.position[:n])
    offsets = np.asarray(gapped.meta["encoder_offset_rad"])
    np.testing.assert_allclose(np.abs(offsets), math.radians(0.1), rtol=1e-12)
    assert 0 < (offsets > 0).sum() < offsets.size  # random signs
    # the same noise draw, shifted by the offset (to the encoder's 2^-16 rad quantum)
    np.testing.assert_allclose(diff, np.broadcast_to(offsets, diff.shape), rtol=0,
                               atol=2.0 ** -16)
    assert "encoder_offset_rad" not in short_sim.meta
    assert gapped.meta["config"]["joint_gaps_s"] == [[4.0, 1.0]]
    assert "joint_gaps_s" not in short_sim.meta["config"]  # the sample logs' sidecars unchanged


@pytest.mark.parametrize("gaps", [((-1.0, 1.0),), ((1.0, 0.0),), ((1.0, math.inf),), (1.0,)])
def test_bad_gaps_are_refused(gaps: object) -> None:
    with pytest.raises(SimulationConfigError, match="joint_gaps_s"):
        SimulationConfig(joint_gaps_s=gaps)  # type: ignore[arg-type]


def test_cli_sensor_options(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "rough.mcap"
    rc = main(["simulate", "--steps", "1", "--seed", "4", "--encoder-bits", "12",
               "--noise-scale", "5", "--encoder-noise-deg", "0.02", "--imu-mount-deg", "2,0,-1",
               "--joint-gap", "3:1", "--imu-gap", "4:0.5", "--joint-rate-hz", "20",
               "--encoder-offset-deg", "0.1", "-o", str(out)])
    assert rc == 0, capsys.readouterr().err
    cfg = json.loads((tmp_path / "rough.truth.json").read_text(encoding="utf-8"))["config"]
    assert cfg["encoder_resolution_rad"] == pytest.approx(2 * math.pi / 4096, rel=1e-15)
    assert cfg["encoder_noise_deg"] == 0.02  # given explicitly: not scaled
    assert cfg["imu_noise_deg"] == pytest.approx(0.25) and cfg["gyro_noise_deg_s"] == 0.1
    assert (cfg["imu_mount_roll_deg"], cfg["imu_mount_yaw_deg"]) == (2.0, -1.0)
    assert cfg["joint_gaps_s"] == [[3.0, 1.0]] and cfg["imu_gaps_s"] == [[4.0, 0.5]]
    assert cfg["joint_rate_hz"] == 20.0 and cfg["encoder_offset_deg"] == 0.1
    tel = ingest(out)
    steps = np.diff(tel.q, axis=0)
    ticks = steps / (2 * math.pi / 4096)
    np.testing.assert_allclose(ticks, np.round(ticks), atol=1e-6)  # 12-bit readings
    assert {g.topic for g in tel.metadata.gaps} == {"/joint_states", "/imu/data"}


@pytest.mark.parametrize("argv", [["--joint-gap", "3"], ["--imu-mount-deg", "2,0"],
                                  ["--encoder-bits", "2"], ["--noise-scale", "-1"]])
def test_cli_bad_sensor_options(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                argv: list[str]) -> None:
    rc = main(["simulate", *argv, "-o", str(tmp_path / "x.mcap")])
    lines = capsys.readouterr().err.strip().splitlines()
    assert rc != 0 and len(lines) == 1 and argv[0] in lines[0]
    assert not any(tmp_path.iterdir())
