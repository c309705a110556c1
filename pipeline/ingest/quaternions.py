"""Batched spherical linear interpolation of unit quaternions (numpy only).

In: sample times ``t`` (M,) s, strictly increasing; unit quaternions ``quat_xyzw`` (M, 4)
(x, y, z, w as in ROS, one attitude of the body frame in {W} per sample); query times
``tq`` (N,) s inside ``[t[0], t[-1]]``. Out: (N, 4) unit quaternions.

Maths (Shoemake 1985): between samples q0 at t_i and q1 at t_{i+1}, with f = (tq - t_i) /
(t_{i+1} - t_i) and q1 sign-flipped so that q0·q1 >= 0 (the shorter arc), cos θ = q0·q1 and

    slerp(q0, q1; f) = sin((1 - f) θ) / sin θ · q0 + sin(f θ) / sin θ · q1,

falling back to the normalised linear blend when θ < 1e-6 rad (the two agree to O(θ²)).
This is the rotation ``scipy.spatial.transform.Slerp`` returns (q0 · exp(f · log(q0⁻¹ q1))),
up to the quaternion's sign; the tests cross-check the two. It lives here because importing
``scipy.spatial`` costs a third of a second, and ingest is run from the shell on every log.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

SMALL_ANGLE_RAD = 1e-6
"""Below this arc the linear blend (then normalised) replaces the sine weights."""


def slerp(t: NDArray[np.float64], quat_xyzw: NDArray[np.float64], tq: NDArray[np.float64]
          ) -> NDArray[np.float64]:
    """Unit quaternions (N, 4) at times ``tq`` (N,) interpolated from samples (M,), (M, 4)."""
    if t.size < 2:
        raise ValueError("slerp needs at least two samples")
    i = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, t.size - 2)
    f = ((tq - t[i]) / (t[i + 1] - t[i]))[:, None]
    q0 = quat_xyzw[i]
    q1 = quat_xyzw[i + 1]
    dot = np.einsum("ij,ij->i", q0, q1)
    sign = np.where(dot < 0.0, -1.0, 1.0)
    q1 = q1 * sign[:, None]
    dot = np.minimum(dot * sign, 1.0)[:, None]
    theta = np.arccos(dot)
    small = theta < SMALL_ANGLE_RAD
    sin_theta = np.where(small, 1.0, np.sin(theta))
    w0 = np.where(small, 1.0 - f, np.sin((1.0 - f) * theta) / sin_theta)
    w1 = np.where(small, f, np.sin(f * theta) / sin_theta)
    out = w0 * q0 + w1 * q1
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    return out
