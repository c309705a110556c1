"""Still-period detection against simulated holds, on several rates and noise levels."""

from __future__ import annotations

import itertools

import numpy as np

from pipeline.estimate.still import noise_sigma, still_mask, still_periods


def _log(rate_hz: float, noise_rad: float, seed: int) -> tuple[np.ndarray, np.ndarray,
                                                                  np.ndarray, list]:
    """Holds of 2-3 s between smooth moves of 1.5 s (one joint at ~0.02 rad/s peak)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0, 30, 1 / rate_hz) + 5.0
    q = np.zeros((t.size, 12))
    holds, now = [], 5.0
    target = np.zeros(12)
    while now < 33:
        hold = rng.uniform(2, 3)
        holds.append((now, now + hold))
        now += hold
        start, new = target.copy(), target.copy()
        new[rng.integers(12)] += rng.choice([-1, 1]) * 0.02
        sel = (t >= now) & (t < now + 1.5)
        s = (t[sel] - now) / 1.5
        q[sel] = start + (new - start) * (3 * s**2 - 2 * s**3)[:, None]
        q[t >= now + 1.5] = new
        target = new
        now += 1.5
    q += rng.normal(0, noise_rad, q.shape)
    gyro = rng.normal(0, 3e-4, (t.size, 3)) + 1e-5
    return t, q, gyro, holds


def test_noise_sigma_recovers_white_noise() -> None:
    rng = np.random.default_rng(0)
    x = np.cumsum(rng.normal(0, 1e-6, (20000, 2)), axis=0) + rng.normal(0, [1e-3, 5e-3],
                                                                            (20000, 2))
    np.testing.assert_allclose(noise_sigma(x), [1e-3, 5e-3], rtol=0.05)


def test_holds_found_at_several_rates_and_noise() -> None:
    for rate, noise, seed in ((50.0, 1.7e-4, 1), (100.0, 5e-4, 2), (20.0, 1e-5, 3)):
        t, q, gyro, holds = _log(rate, noise, seed)
        found = still_periods(t, q, gyro)
        clipped = [(a, min(b, t[-1])) for a, b in holds if a < t[-1]]
        inside = [h for h in clipped if h[1] - h[0] >= 1.6]
        assert len(found) == len(inside), (rate, noise)
        for p, (a, b) in zip(found, inside, strict=True):
            assert a - 0.3 <= p.t_start <= a + 0.5 and b - 0.5 <= p.t_end <= b + 0.3
        mask = still_mask(t, q, gyro)
        moving = np.zeros(t.size, bool)
        for (_, b), (a2, _) in itertools.pairwise(holds):
            moving |= (t > b + 0.25) & (t < a2 - 0.25)  # smooth moves start at rest
        assert not (mask & moving).any()  # never still while a joint moves


def test_body_rotation_without_joint_motion_is_not_still() -> None:
    t, q, gyro, _ = _log(50.0, 1e-4, 4)
    q[:] = q[0]
    gyro[(t > 10) & (t < 14), 2] += 0.01  # the body turns (e.g. on a turntable)
    mask = still_mask(t, q, gyro)
    assert not mask[(t > 10.3) & (t < 13.7)].any() and mask[(t > 16)].all()
