"""Whole-robot statics (pipeline.statics.pose): a flagged sample has no torques, not an error."""

from __future__ import annotations

import numpy as np

from pipeline.robot.model import Robot
from pipeline.robot.poses import driving_pose
from pipeline.statics.pose import pose_statics
from pipeline.statics.springs import Springs


def test_flagged_sample_gets_nan_torques_and_the_others_balance(athlete: Robot) -> None:
    """Two samples of the driving pose on springs, the second expected with foot 1 lifted
    (the spring solution loads all six): the second is flagged with NaN forces and torques,
    the first is in equilibrium (sum F_z = W) with the same torques as when solved alone."""
    base, q = driving_pose(athlete)
    bases, qs = np.stack([base, base]), np.stack([q, q])
    expected = np.ones((2, 6), bool)
    expected[1, 0] = False
    springs = Springs.uniform(6)
    st = pose_statics(athlete, bases, qs, springs=springs, lift_m=np.zeros((2, 6)),
                      loaded=expected, on_failure="flag")
    assert st.ok.tolist() == [True, False]
    assert np.isnan(st.forces_world_n[1]).all() and np.isnan(st.tau_nm[1]).all()
    assert np.isnan(st.max_ratio[1])
    np.testing.assert_allclose(st.forces_world_n[0, :, 2].sum(), athlete.weight_n, rtol=1e-9)
    alone = pose_statics(athlete, base, q, springs=springs, lift_m=np.zeros((1, 6)))
    np.testing.assert_allclose(st.tau_nm[0], alone.tau_nm[0], rtol=1e-12, atol=1e-9)
