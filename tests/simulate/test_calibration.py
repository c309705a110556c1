"""The calibration routine: held symmetric/asymmetric poses and single-leg lifts, with laser
corner heights and tire compressions only while still, at the configured noise."""

from __future__ import annotations

import numpy as np

from pipeline.logio.topics import CORNER_HEIGHTS_TOPIC, TIRE_COMPRESSION_TOPIC
from pipeline.robot.model import Robot
from pipeline.simulate.calibration_routine import calibration_plan
from pipeline.simulate.config import SimulationConfig
from pipeline.simulate.run import Simulation
from pipeline.simulate.sensors import corner_heights, corner_points_base_m


def test_routine_covers_symmetric_asymmetric_and_single_leg_lifts(athlete: Robot) -> None:
    plan = calibration_plan(athlete)
    assert plan.kind == "calibration"
    kinds = [m.kind for m in plan.moves]
    assert set(kinds) == {"shift", "lift", "plant"}
    assert sorted(m.leg for m in plan.moves if m.kind == "lift") == [1, 2, 3, 4, 5, 6]
    heights = {round(float(m.goal.base_pose[2]), 3) for m in plan.moves}
    assert len(heights) >= 3  # symmetric poses at three heights
    xy = np.array([m.goal.base_pose[:2] for m in plan.moves])
    assert np.abs(xy).max() > 0.1  # asymmetric (shifted) poses
    tilts = np.array([m.goal.base_pose[3:5] for m in plan.moves])
    assert np.abs(tilts).max() > 0.01  # tilted poses
    for m in plan.moves:  # every move starts where the previous ended
        if m.index:
            np.testing.assert_array_equal(m.start.base_pose, plan.moves[m.index - 1].goal.base_pose)


def _ranges(sim: Simulation) -> dict[str, object]:
    return {r.topic: r for r in sim.streams.ranges}


def test_ranges_only_while_still_and_with_their_noise(calibration_sim: Simulation,
                                                      athlete: Robot) -> None:
    sim = calibration_sim
    cfg = SimulationConfig(**sim.meta["config"])
    ranges = _ranges(sim)
    assert set(ranges) == {CORNER_HEIGHTS_TOPIC, TIRE_COMPRESSION_TOPIC}
    corners = ranges[CORNER_HEIGHTS_TOPIC]
    tires = ranges[TIRE_COMPRESSION_TOPIC]
    t_rel = (corners.header_stamp_ns - cfg.t0_ns) * 1e-9  # type: ignore[attr-defined]
    assert sim.schedule.is_still(t_rel).all()
    assert len(corners) > 1000  # type: ignore[arg-type]
    assert set(corners.frame_id) == {f"corner_{k}" for k in range(1, 7)}  # type: ignore[attr-defined]
    assert set(tires.frame_id) == {f"tire_{k}" for k in range(1, 7)}  # type: ignore[attr-defined]
    # truth at the nearest joint-state sample (the robot holds still, so it is the same pose)
    idx = np.searchsorted(sim.joint_clock.t_s, t_rel).clip(max=len(sim.joint_clock) - 1)
    k = np.array([int(f.split("_")[1]) - 1 for f in corners.frame_id])  # type: ignore[attr-defined]
    h_true = corner_heights(athlete, sim.truth.base_pose[idx])[np.arange(len(idx)), k]
    err = corners.range_m - h_true  # type: ignore[attr-defined]
    assert abs(err.std() / cfg.laser_noise_m - 1) < 0.06
    assert abs(err.mean()) < 4 * cfg.laser_noise_m / np.sqrt(len(err))
    c_true = np.maximum(sim.physics.compliant.compression_m[idx, k], 0)
    c_err = tires.range_m - c_true  # type: ignore[attr-defined]
    assert abs(c_err.std() / cfg.compression_noise_m - 1) < 0.06
    # compressions are a few cm on loaded tires and ~0 on a lifted one
    assert 0.015 < np.median(c_true) < 0.06
    lifted = sim.physics.lift_m[idx, k] > 0.05
    assert lifted.any() and np.abs(tires.range_m[lifted]).max() < 5 * cfg.compression_noise_m  # type: ignore[attr-defined]


def test_corner_geometry(athlete: Robot) -> None:
    pts = corner_points_base_m(athlete)
    np.testing.assert_allclose(np.linalg.norm(pts[:, :2], axis=1), 1.375)
    np.testing.assert_allclose(np.rad2deg(np.arctan2(pts[:, 1], pts[:, 0])) % 360,
                               [30, 90, 150, 210, 270, 330])
    level = np.array([[0.0, 0.0, 2.0, 0, 0, 0, 1]])
    np.testing.assert_allclose(corner_heights(athlete, level), 1.70)


def test_sag_differs_between_feet_with_unequal_springs(calibration_sim: Simulation) -> None:
    """What the routine exists for: unequal true springs tilt the symmetric pose measurably."""
    still = calibration_sim.schedule.is_still(calibration_sim.joint_clock.t_s)
    comp = calibration_sim.physics.compliant.compression_m[still & (
        calibration_sim.physics.lift_m.max(axis=1) == 0)]
    spread = comp.max(axis=1) - comp.min(axis=1)
    assert np.median(spread) > 0.003  # mm-level differences the lasers (1 mm) can see
