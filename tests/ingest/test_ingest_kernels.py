"""ingest's own numpy kernels against the libraries they stand in for: slerp against scipy's
``Slerp``, the partition median against ``np.median``."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from pipeline.ingest.align import median
from pipeline.ingest.quaternions import slerp


def _random_track(rng: np.random.Generator, m: int, step_rad: float) -> np.ndarray:
    """Unit quaternions (m, 4) of a random walk with steps up to ``step_rad``, signs random
    (q and -q are the same attitude; the kernel must take the short arc)."""
    steps = Rotation.from_rotvec(rng.uniform(-1, 1, (m, 3)) * step_rad / np.sqrt(3))
    rot = Rotation.identity()
    out = []
    for s in steps:
        rot = s * rot
        out.append(rot.as_quat())
    q = np.array(out)
    return q * rng.choice([-1.0, 1.0], size=(m, 1))


@pytest.mark.parametrize("step_rad", [1e-9, 1e-4, 0.3, 2.5])
def test_slerp_matches_scipy(step_rad: float) -> None:
    rng = np.random.default_rng(42)
    m = 200
    t = np.cumsum(rng.uniform(0.005, 0.02, m))
    q = _random_track(rng, m, step_rad)
    tq = np.sort(rng.uniform(t[0], t[-1], 2000))
    tq[:3] = t[0], t[-1], t[57]  # the ends and a sample instant
    got = slerp(t, q, tq)
    ref = Slerp(t, Rotation.from_quat(q))(tq)
    angle = (ref.inv() * Rotation.from_quat(got)).magnitude()
    assert angle.max() < 1e-9
    np.testing.assert_allclose(np.linalg.norm(got, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(got[2], q[57], atol=1e-12)  # a sample is returned as given


def test_slerp_midpoint_of_a_quarter_turn() -> None:
    t = np.array([0.0, 1.0])
    q = np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]])
    mid = slerp(t, q, np.array([0.5]))[0]
    np.testing.assert_allclose(mid, [0.0, 0.0, np.sin(np.pi / 8), np.cos(np.pi / 8)],
                               atol=1e-15)


@pytest.mark.parametrize("n", [1, 2, 3, 10, 11, 1000])
def test_median_matches_numpy(n: int) -> None:
    rng = np.random.default_rng(n)
    for values in (rng.normal(size=n), rng.integers(-10**12, 10**12, size=n),
                   rng.integers(0, 3, size=n)):
        assert median(values) == pytest.approx(float(np.median(values)), rel=0, abs=1e-9)
    with_nan = rng.normal(size=n)
    with_nan[n // 2] = np.nan
    assert np.isnan(median(with_nan))
