"""The calibration's measurement model against the simulator's physics (an independent
pipeline: commanded pose -> IK -> solve_compliant -> truth pose -> sensor geometry) and its
implicit-function Jacobian against plain finite differences of the full spring-mass solve."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from calibration.model import CalibrationModel
from calibration.params import Layout
from calibration.rig import default_rig
from calibration.stance import stance
from pipeline.robot.model import Robot
from pipeline.simulate import sensors
from pipeline.simulate.calibration_routine import calibration_plan
from pipeline.simulate.config import SimulationConfig
from pipeline.simulate.run import physics
from pipeline.simulate.springs_truth import true_springs
from pipeline.simulate.trajectory import schedule_plan
from pipeline.statics.springs import Springs


@pytest.fixture(scope="module")
def held(athlete: Robot) -> tuple[np.ndarray, object]:
    """Mid-hold instants of a calibration routine at a standing height of 1.9 m."""
    cfg = SimulationConfig()
    plan = calibration_plan(athlete, height_m=1.9, tilt_deg=4.0)
    sched = schedule_plan(plan, cfg, cfg.calibration_hold_s)
    return np.array([(a + b) / 2 for a, b in sched.still_windows()]), sched


@pytest.fixture(scope="module")
def springs() -> Springs:
    return true_springs(6, np.random.default_rng(123))


def test_stance_recovers_the_commanded_pose_from_joint_angles(athlete: Robot, held) -> None:
    t, sched = held
    state = physics(athlete, sched, Springs.uniform(6), t)
    st = stance(athlete, state.q_rad)
    # the body's height and tilt above the ground follow from q alone (x, y, yaw are free)
    np.testing.assert_allclose(st.base_pose[:, 2], state.base_pose_commanded[:, 2], atol=1e-9)
    tilt = Rotation.from_quat(st.base_pose[:, 3:]).as_matrix()[:, 2, :]
    tilt_cmd = Rotation.from_quat(state.base_pose_commanded[:, 3:]).as_matrix()[:, 2, :]
    np.testing.assert_allclose(tilt, tilt_cmd, atol=1e-12)
    np.testing.assert_allclose(st.lift_m, state.lift_m, atol=1e-9)
    assert (~st.planted).sum() == 6  # one lifted foot in each of the six lift holds


def test_predictions_equal_the_simulators_truth_at_the_true_springs(
        athlete: Robot, held, springs: Springs) -> None:
    t, sched = held
    state = physics(athlete, sched, springs, t)
    model = CalibrationModel(stance(athlete, state.q_rad), athlete.weight_n,
                             default_rig(athlete).corners_base_m, Layout(6, tangential=True))
    theta = np.log(np.concatenate([springs.k_zz_n_per_m, springs.k_xx_n_per_m]))
    # k_xx != k_yy in the truth: the model ties them; use an isotropic-tangential truth
    iso = Springs.create(6, springs.k_xx_n_per_m, springs.k_xx_n_per_m, springs.k_zz_n_per_m)
    state = physics(athlete, sched, iso, t)
    pred = model.predict(theta)
    np.testing.assert_allclose(pred.corner_m, sensors.corner_heights(athlete, state.base_pose),
                               atol=1e-9)
    np.testing.assert_allclose(pred.tire_m, np.maximum(state.compliant.compression_m, 0),
                               atol=1e-9)
    up = Rotation.from_quat(state.base_pose[:, 3:]).as_matrix()[:, 2, :]
    np.testing.assert_allclose(pred.up_imu, up, atol=1e-12)
    np.testing.assert_allclose(pred.forces_world_n, state.compliant.forces_world_n, atol=1e-6)


@pytest.mark.parametrize("layout", [Layout(6), Layout(6, tangential=True, imu_mount=True),
                                    Layout(6, two_stage=True)])
def test_implicit_jacobian_matches_finite_differences_of_the_solver(
        athlete: Robot, held, springs: Springs, layout: Layout) -> None:
    t, sched = held
    state = physics(athlete, sched, springs, t)
    model = CalibrationModel(stance(athlete, state.q_rad), athlete.weight_n,
                             default_rig(athlete).corners_base_m, layout)
    theta = layout.initial(springs)
    if layout.two_stage:  # a break load inside the range of the foot loads
        theta[-1] = np.log(1700.0)
    if layout.imu_mount:
        theta[-3:] = [0.01, -0.02, 0.03]
    _, jac = model.jacobian(theta)
    fd = np.empty_like(jac)
    for j in range(layout.size):
        step = np.zeros(layout.size)
        step[j] = 1e-5
        fd[:, :, j] = (model.predict(theta + step).stacked()
                       - model.predict(theta - step).stacked()) / 2e-5
    scale = np.abs(fd).max(axis=(0, 1))
    assert np.all(scale > 0)
    # per column to 1e-5 relative, with a floor for the weak tangential columns (their
    # sensitivities sit at the finite differences' round-off, 1e-9 of the strongest)
    np.testing.assert_array_less(np.abs(jac - fd).max(axis=(0, 1)),
                                 1e-5 * scale + 1e-8 * scale.max())
