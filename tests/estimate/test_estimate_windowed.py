"""The windowed runner (what ``swaylab estimate`` uses) against one in-memory estimate."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from pipeline.estimate import forked, read_estimate
from pipeline.estimate.windowed import discard_work, estimate_log, window_rows
from tests.estimate.conftest import SAMPLES, Case


@pytest.fixture(scope="module")
def windowed(sample_reference: Case, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("win")
    estimate_log(SAMPLES / "walk_reference.mcap", sample_reference.robot, out_dir=out,
                 springs=sample_reference.springs, window_s=20.0)  # three windows
    discard_work(out)
    return out


def test_windows_agree_with_one_estimate(windowed: Path, sample_reference: Case) -> None:
    whole, win = sample_reference.est, read_estimate(windowed)
    assert len(win) == len(whole)
    np.testing.assert_array_equal(win.t, whole.t)
    w6 = sample_reference.robot.weight_n / 6
    assert np.abs(win.forces - whole.forces).max() < 0.002 * w6
    assert np.abs(win.tau_ratio - whole.tau_ratio).max() < 0.002
    np.testing.assert_array_equal(win.in_contact, whole.in_contact)
    assert np.abs(win.base_pose[:, :3] - whole.base_pose[:, :3]).max() < 1e-3
    assert [(m.kind, m.leg, m.step) for m in win.moves] == [
        (m.kind, m.leg, m.step) for m in whole.moves]
    assert [(s.step, s.leg) for s in win.steps] == [(s.step, s.leg) for s in whole.steps]
    assert [(f.leg, f.step) for f in win.footfalls] == [(f.leg, f.step) for f in whole.footfalls]
    for a, b in zip(win.footfalls, whole.footfalls, strict=True):
        assert abs(a.t_down - b.t_down) < 0.05 and abs(a.ground_z_m - b.ground_z_m) < 5e-4
    assert [(g.index, g.first_step, g.n_steps) for g in win.segments] == [(0, 1, 8)]
    z = (win.effort_bias - sample_reference.bias) / win.effort_bias_sigma
    assert np.abs(z).max() <= 3.0
    np.testing.assert_allclose(win.tau_measured, sample_reference.tel.effort - win.effort_bias,
                               atol=1e-9)


def test_windowed_accuracy_against_truth(windowed: Path, sample_reference: Case) -> None:
    win = read_estimate(windowed)
    err = win.forces - sample_reference.truth["forces"]
    rms = np.sqrt(np.mean((err ** 2).sum(axis=-1)))
    assert rms <= 0.01 * sample_reference.robot.weight_n / 6
    assert np.abs(win.tau_ratio - sample_reference.truth["tau_ratio"]).max() <= 0.02
    assert not (windowed / ".work").exists()


@pytest.mark.skipif(not forked.can_fork(), reason="windows run in forked processes on Linux")
def test_parallel_windows_equal_sequential(sample_reference: Case) -> None:
    """Steps 5-8 of the windows in two forked processes (steps 1-4 chained in this one) give
    the sequential estimate bit for bit: the same computations on the same inputs (the start
    pose of each window is its predecessor's pre-sag pose in both), only elsewhere; five
    windows, so that the workers overlap and hand their results back out of step."""
    robot, springs = sample_reference.robot, sample_reference.springs
    runs = [estimate_log(sample_reference.tel, robot, springs=springs, window_s=12.0,
                         workers=w) for w in (1, 2)]
    seq, par = runs
    assert len(seq.t) == len(sample_reference.tel.t)
    for name in ("base_pose", "base_pose_presag", "forces", "forces_pinv", "in_contact",
                 "lift_m", "tau", "tau_ratio", "max_tau_ratio", "critical_joint", "valid",
                 "still", "tau_measured", "max_tau_ratio_measured", "effort_bias"):
        np.testing.assert_array_equal(np.asarray(getattr(par, name)),
                                      np.asarray(getattr(seq, name)), err_msg=name)
    for name in ("moves", "steps", "footfalls", "slips", "segments"):
        a, b = getattr(par, name), getattr(seq, name)
        assert len(a) == len(b), name
        for x, y in zip(a, b, strict=True):
            for f in dataclasses.fields(x):
                u, v = getattr(x, f.name), getattr(y, f.name)
                assert np.array_equal(u, v, equal_nan=True) if isinstance(u, np.ndarray) \
                    else (u == v or (u != u and v != v)), f"{name}.{f.name}"
    assert par.warnings == seq.warnings
    assert len(seq.steps) == 8
    assert len(window_rows(np.asarray(seq.t), 12.0)) == 5
