"""Downhill slips on a slope (thesis §7.5.4: ATHLETE's loaded feet slid up to 5 cm downhill
at 14 deg): the first two steps of the reference gait placed on the slope with a level
chassis (the shipped quadruped on 14 deg; ATHLETE on 10 deg, the steepest whole degree at
which its uphill leg 6 still reaches its first footfall within its joint limits), two feet
sliding 1 cm and 5 cm downhill while loaded. The simulated slide follows the plane (the foot
and the ground under it drop by the slope's rise), and the estimator
(``estimate(slope_ground=True)``) finds each slide on its leg within 0.5 s of its start with
its distance and direction within 20 % (or 5 mm) of the truth sidecar's."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from pipeline.estimate import Estimate, estimate
from pipeline.gait import plan_reference_gait
from pipeline.gait.slope import Slope, place_on_slope
from pipeline.ingest import ingest
from pipeline.logio import write_log
from pipeline.robot.model import Robot, default_robot, load_robot_file
from pipeline.robot.quadruped import quadruped_robot_file
from pipeline.simulate import SimulationConfig, build_plan, first_steps, simulate, true_springs

CASES = {
    # robot, slope deg, slips (t s, leg, dx, dy m; downhill is -x): feet that stand all walk
    "athlete": (10.0, ((4.0, 1, -0.01, 0.0), (11.0, 3, -0.05, 0.0))),
    "quadruped": (14.0, ((5.0, 1, -0.01, 0.0), (12.0, 3, -0.05, 0.0))),
}


def _robot(name: str) -> Robot:
    return default_robot() if name == "athlete" else load_robot_file(quadruped_robot_file())


@pytest.fixture(scope="module", params=sorted(CASES))
def walk(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
         ) -> tuple[Estimate, dict[str, Any], Any, Slope]:
    name = request.param
    deg, slips = CASES[name]
    robot = _robot(name)
    if name == "athlete":
        plan = first_steps(plan_reference_gait(robot), 2)
        springs = true_springs(robot.n_legs, np.random.default_rng(2))
    else:
        plan = build_plan(robot, "reference", n_steps=2)
        assert robot.default_k_zz_n_m is not None
        springs = true_springs(robot.n_legs, np.random.default_rng(2),
                               nominal_k_n_per_m=robot.default_k_zz_n_m)
    sp = place_on_slope(robot, plan, Slope.from_degrees(deg))
    sim = simulate(robot, sp.plan, springs,
                   SimulationConfig(seed=3, joint_rate_hz=20.0, slips=slips))
    path = write_log(sim.streams, tmp_path_factory.mktemp(name) / "slip.mcap", "mcap")
    est = estimate(ingest(path, joint_names=robot.joint_names), robot, slope_ground=True,
                   springs=springs, imu_mounting_rotvec_rad=np.zeros(3))
    return est, sim.meta, sim.physics, sp.slope


def test_the_slid_foot_stays_on_the_slope(walk: tuple) -> None:
    _, meta, ph, slope = walk
    c = ph.contacts_commanded_m
    for tr in meta["slips"]:
        k = tr["leg"] - 1
        # every planted foot (the slid one too) on the plane, before and after its slide
        np.testing.assert_allclose(c[:, k, 2] - slope.height_m(c[:, k]), 0.0, atol=1e-9)
        assert np.ptp(c[:, k, 0]) == pytest.approx(abs(tr["dx_m"]), abs=1e-9)
        assert np.ptp(c[:, k, 2]) == pytest.approx(
            abs(tr["dx_m"]) * math.tan(slope.angle_rad), abs=1e-9)


def test_downhill_slips_found_with_time_leg_distance(walk: tuple) -> None:
    est, meta, _, _ = walk
    truth = meta["slips"]
    # every sample solved: the IMU gives the tilt of the inclined support, also where the
    # slope taken as level would put the CoM outside the quadruped's three feet
    assert est.valid.all()
    assert sorted(t["distance_m"] for t in truth) == [0.01, 0.05]
    assert len(est.slips) == len(truth), est.slips
    for tr in truth:
        (s,) = [s for s in est.slips if s.leg == tr["leg"]
                and abs(s.t_start - tr["t_start"]) <= 0.5]
        tol = max(0.2 * tr["distance_m"], 0.005)
        assert abs(s.distance_m - tr["distance_m"]) <= tol
        assert np.hypot(s.dx_m - tr["dx_m"], s.dy_m - tr["dy_m"]) <= tol
        assert s.dx_m < 0  # downhill
