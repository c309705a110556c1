"""Gait formula for L = 4, 6, 8 legs (thesis §3.5.1, eqs. 3.9-3.10) and the before-lift body
placement's geometry (§3.3.1), checked independently of the code's own SSM."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from pipeline.gait.crawl import nearest_feasible, support_edges
from pipeline.gait.errors import GaitPlanningError
from pipeline.gait.formula import duty_factor, gait_formula, step_sequence
from pipeline.robot.model import Robot

QUAD_HIPS = np.array([[0.36, 0.22], [0.36, -0.22], [-0.36, 0.22], [-0.36, -0.22]])  # LF RF LH RH
OCTO_HIPS = np.array([[x, y] for y in (0.3, -0.3) for x in (0.9, 0.3, -0.3, -0.9)])
"""Legs 1-4 on the left front to rear, 5-8 on the right front to rear."""


def test_quadruped_crawl_is_the_lateral_sequence() -> None:
    seq = step_sequence(QUAD_HIPS, 0.0, "wave")
    # RH, RF, LH, LF: each hind foot followed by the fore foot of its side
    assert seq == (4, 2, 3, 1)
    g = gait_formula(seq)
    assert g.beta == pytest.approx(0.75)
    assert g.sequence == seq
    # placement of leg k lags leg 1 by phi_k cycles: LF last (phi 0), RH first (-3/4)
    assert np.allclose(g.phi, [0.0, -0.5, -0.25, -0.75])
    assert step_sequence(QUAD_HIPS, 0.0, "reverse_wave") == (2, 4, 1, 3)
    # walking backwards the hind legs lead: fore-then-hind on each side swaps
    assert step_sequence(QUAD_HIPS, np.pi, "wave") == (1, 3, 2, 4)


def test_sequence_follows_the_hips_not_the_leg_order() -> None:
    perm = np.array([2, 0, 3, 1])  # the same robot, its legs listed in another order
    seq = step_sequence(QUAD_HIPS[perm], 0.0, "wave")
    assert tuple(int(perm[i - 1]) + 1 for i in seq) == (4, 2, 3, 1)


def test_hexapod_and_octopod_sequences(athlete: Robot) -> None:
    hips = athlete.placement_pos_m[:, 0, :2]
    assert step_sequence(hips, 0.0, "reverse_wave") == (6, 5, 4, 1, 2, 3)
    assert step_sequence(hips, 0.0, "wave") == (4, 5, 6, 3, 2, 1)
    assert gait_formula((6, 5, 4, 1, 2, 3)).beta == pytest.approx(5 / 6)
    assert step_sequence(OCTO_HIPS, 0.0, "wave") == (8, 7, 6, 5, 4, 3, 2, 1)
    assert step_sequence(OCTO_HIPS, 0.0, "reverse_wave") == (5, 6, 7, 8, 1, 2, 3, 4)
    assert gait_formula(step_sequence(OCTO_HIPS, 0.0, "wave")).beta == pytest.approx(7 / 8)
    # sideways (+y): x > 0 is now the right side, legs 1-4 (y > 0) its front; equal
    # distances along the heading go by the angle to it (leg 2 at x = 0.3 before leg 1)
    assert step_sequence(OCTO_HIPS, np.pi / 2, "wave") == (6, 5, 1, 2, 7, 8, 4, 3)


def test_duty_factor_of_a_discontinuous_gait() -> None:
    assert duty_factor(4) == pytest.approx(0.75)
    assert duty_factor(4, 0.5) == pytest.approx(0.875)  # half the cycle in body shifts
    for n in (4, 5, 6, 8):
        assert duty_factor(n, 0.3) >= (n - 1) / n
    with pytest.raises(GaitPlanningError, match="shift_fraction"):
        duty_factor(4, 1.0)


def _inside_margin(points: np.ndarray, p: np.ndarray) -> float:
    """Signed distance of p to the hull of points (positive inside), by scipy's Qhull."""
    hull = ConvexHull(points)
    # equations: n . x + c <= 0 inside, n outward unit
    return float(-(hull.equations[:, :2] @ p + hull.equations[:, 2]).max())


def test_nearest_feasible_places_the_com_at_the_margin() -> None:
    tri = np.array([[0.36, -0.22], [-0.36, 0.22], [-0.36, -0.22]])  # RF LH RH: LF lifted
    a, n = support_edges(tri)
    margin = 0.04
    offset = np.array([0.01, -0.005])  # CoM - body position
    b = margin + np.einsum("ei,ei->e", n, a) - n @ offset
    p = nearest_feasible(np.zeros(2), n, b)
    assert p is not None
    assert _inside_margin(tri, p + offset) == pytest.approx(margin, abs=1e-12)
    # nearest: no feasible point closer to the desired one (a grid search)
    g = np.stack(np.meshgrid(np.linspace(-0.4, 0.4, 161), np.linspace(-0.3, 0.3, 121)),
                 -1).reshape(-1, 2)
    ok = np.array([_inside_margin(tri, x + offset) >= margin for x in g])
    assert np.linalg.norm(g[ok], axis=1).min() >= np.linalg.norm(p) - 1e-9
    # a desired point already inside is kept
    inside = np.array([-0.2, -0.1])
    assert np.allclose(nearest_feasible(inside, n, b), inside)
    # a margin larger than the inradius: no position
    assert nearest_feasible(np.zeros(2), n, 0.5 + np.einsum("ei,ei->e", n, a)) is None
