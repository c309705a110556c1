"""Stability margins (thesis §3.3) on hand-checkable support patterns."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.gait.stability import conservative_stability_margin, nesm, static_stability_margin

SQUARE = np.array([[1.0, 1.0, 0.0], [-1.0, 1.0, 0.0], [-1.0, -1.0, 0.0], [1.0, -1.0, 0.0]])


def test_ssm_square() -> None:
    allfeet = np.ones(4, bool)
    assert static_stability_margin(SQUARE, allfeet, np.array([0.0, 0.0, 2.0])) == pytest.approx(1.0)
    assert static_stability_margin(SQUARE, allfeet, np.array([0.7, 0.2, 2.0])) == pytest.approx(0.3)
    outside = static_stability_margin(SQUARE, allfeet, np.array([1.5, 0.0, 2.0]))
    assert outside == pytest.approx(-0.5)
    # a triangle of three feet: CoM on the hypotenuse's far side is outside
    tri = np.array([True, True, False, True])
    com = np.array([-0.5, -0.5, 1.0])
    assert static_stability_margin(SQUARE, tri, com) < 0
    assert static_stability_margin(SQUARE, np.array([True, True, False, False]), com) == -np.inf


def test_conservative_margin_is_the_worst_three_foot_triangle() -> None:
    # square, CoM at centre: every triangle passes through the centre -> margin 0
    m = conservative_stability_margin(SQUARE, np.ones(4, bool), np.array([0.0, 0.0, 1.0]))
    assert m == pytest.approx(0.0, abs=1e-12)
    m2 = conservative_stability_margin(SQUARE, np.ones(4, bool), np.array([0.3, 0.3, 1.0]))
    assert m2 == pytest.approx(-0.6 / np.sqrt(2))
    assert np.isnan(conservative_stability_margin(SQUARE, np.array([1, 1, 1, 0], bool),
                                                  np.zeros(3)))


def test_nesm_flat_ground_equals_height_gain() -> None:
    com = np.array([0.2, 0.0, 2.0])
    # nearest edge x = 1: horizontal distance 0.8, height 2 -> sqrt(0.8^2 + 2^2) - 2
    assert nesm(SQUARE, np.ones(4, bool), com) == pytest.approx(np.hypot(0.8, 2.0) - 2.0)
    # raising the near edge (x = 1) by 0.5 m leaves the CoM 1.5 m above it: the margin is the
    # height gain sqrt(0.1^2 + 1.5^2) - 1.5 (horizontal edge, gamma = 0)
    tilted = SQUARE.copy()
    tilted[[0, 3], 2] = 0.5
    near = np.array([0.9, 0.0, 2.0])
    assert nesm(tilted, np.ones(4, bool), near) == pytest.approx(np.hypot(0.1, 1.5) - 1.5)
    assert nesm(SQUARE, np.ones(4, bool), near) == pytest.approx(np.hypot(0.1, 2.0) - 2.0)
    assert nesm(SQUARE, np.ones(4, bool), np.array([1.2, 0.0, 2.0])) < 0
