"""Local-polynomial smoothing of sampled signals (Savitzky-Golay, ``scipy.signal``).

In: sample times t (N,) s and a signal (N, ...) sampled on them. Out: the smoothed signal and
its time derivative, same shapes. The window is given in seconds and converted with the median
sample period, so logs at 50 or 100 Hz get the same time resolution. A cubic fit over 0.25 s
keeps the minimum-jerk moves of a walking robot (their third derivative jumps at move edges)
to a few micrometres of foot position while dividing white encoder noise by about two.
A log with gaps (a sample step longer than ``GAP_FACTOR`` median periods: a dropped link) is
smoothed segment by segment, so no fit spans a gap.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import savgol_filter

SMOOTH_WINDOW_S = 0.25
"""Width of the smoothing window, s."""
POLYORDER = 3
GAP_FACTOR = 3.0
"""A sample step longer than this many median periods is a gap (as ingest counts them)."""


def window_samples(t_s: np.ndarray, window_s: float) -> int:
    """Odd number of samples spanning ``window_s`` at the median period of ``t_s`` (>= 1)."""
    if t_s.size < 2:
        return 1
    dt = float(np.median(np.diff(t_s)))
    n = round(window_s / dt) if dt > 0 else 1
    return max(1, n | 1)


def segments(t_s: np.ndarray) -> np.ndarray:
    """(S, 2) [start, end) sample ranges of ``t_s`` (N,) between gaps (``GAP_FACTOR``)."""
    if t_s.size < 2:
        return np.array([[0, t_s.size]])
    dt = np.diff(t_s)
    cut = np.flatnonzero(dt > GAP_FACTOR * float(np.median(dt))) + 1
    edges = np.r_[0, cut, t_s.size]
    return np.stack([edges[:-1], edges[1:]], axis=1)


def smooth(t_s: np.ndarray, x: np.ndarray, window_s: float = SMOOTH_WINDOW_S,
           deriv: int = 0) -> np.ndarray:
    """Savitzky-Golay smoothing (``deriv=0``) or derivative (``deriv=1``, units of x per s)
    of ``x`` (N, ...) along axis 0, each gap-free segment on its own. Too short a log (or
    window, or segment) returns ``x`` unchanged (or the finite-difference gradient)."""
    seg = segments(t_s)
    if len(seg) > 1:
        dt = float(np.median(np.diff(t_s)))
        out = np.empty(x.shape, dtype=float)
        for a, b in seg:  # one pass per gap-free segment
            out[a:b] = _smooth_uniform(t_s[a:b], x[a:b], window_s, deriv, dt)
        return out
    return _smooth_uniform(t_s, x, window_s, deriv, None)


def _smooth_uniform(t_s: np.ndarray, x: np.ndarray, window_s: float, deriv: int,
                    dt_s: float | None) -> np.ndarray:
    """:func:`smooth` of one gap-free stretch; ``dt_s`` the whole log's median period."""
    if dt_s is not None and t_s.size >= 2:
        n = max(1, round(window_s / dt_s) | 1)
    else:
        n = window_samples(t_s, window_s)
    if n <= POLYORDER + 1 or x.shape[0] < n:
        if deriv == 0:
            return np.array(x, dtype=float)
        if x.shape[0] < 2:
            return np.zeros_like(x, dtype=float)
        return np.gradient(x, t_s, axis=0)
    dt = dt_s if dt_s is not None else float(np.median(np.diff(t_s)))
    return savgol_filter(x, n, POLYORDER, deriv=deriv, delta=dt, axis=0, mode="interp")
