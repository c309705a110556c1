"""Slips for the simulator: a planted foot that slides on the ground (thesis §7.5.4: ATHLETE
slid downhill by up to 5 cm on the 14° slope).

In: slips (t in s since the run start, leg 1-based, dx, dy in m in {W}), the timed
:class:`~pipeline.simulate.trajectory.Schedule` and sample times (N,) s. Out: the offset of
every foot's contact target (N, L, 2) m in {W}, added before the inverse kinematics, and the
slips' truth records.

At time t the foot slides by (dx, dy) with a minimum-jerk profile over ``SLIP_S`` (the body
stays where it was commanded: the leg's joints take up the slide). The foot then rests at
its new place until its next lift, rises there and swings back onto the plan's path: the
offset fades out with a minimum-jerk profile over that swing. A slip must start while its
foot is planted and end before the foot's next lift (SimulationConfigError otherwise).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pipeline.simulate.errors import SimulationConfigError

SLIP_S = 0.5
"""Duration of a slide, s."""


def _min_jerk(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def slips(values: Any, n_legs: int | None = None) -> tuple[tuple[float, int, float, float], ...]:
    """Validated (t_s, leg, dx_m, dy_m) quadruples (SimulationConfigError naming the bad one)."""
    try:
        out = tuple((float(t), int(leg), float(dx), float(dy)) for t, leg, dx, dy in values)
    except (TypeError, ValueError) as err:
        raise SimulationConfigError(
            f"slips must be (t_s, leg, dx_m, dy_m) quadruples, got {values!r}") from err
    for t, leg, dx, dy in out:
        if not all(np.isfinite([t, dx, dy])) or t < 0 or leg < 1 or (
                n_legs is not None and leg > n_legs):
            raise SimulationConfigError(
                f"slip ({t:g}, {leg}, {dx:g}, {dy:g}): needs t >= 0 s, a leg 1..{n_legs or 'L'}"
                " and finite dx, dy in m")
    return out


def _moves_of(schedule: Any, leg: int) -> list[tuple[str, float, float]]:
    return [(tm.move.kind, tm.t_start, tm.t_end) for tm in schedule.moves
            if tm.move.leg == leg]


def slip_offsets(schedule: Any, slip_list: tuple[tuple[float, int, float, float], ...],
                 n_legs: int, t_s: np.ndarray) -> np.ndarray:
    """(N, L, 2) m: every foot's contact-target offset at times ``t_s`` (module docstring)."""
    t = np.asarray(t_s, dtype=float)
    out = np.zeros((t.size, n_legs, 2))
    for t0, leg, dx, dy in slip_list:
        if leg > n_legs:
            raise SimulationConfigError(f"slip at {t0:g} s: leg {leg} does not exist (the "
                                        f"robot has {n_legs} legs)")
        own = _moves_of(schedule, leg)
        for _kind, a, b in own:
            if a < t0 + SLIP_S and b > t0:
                raise SimulationConfigError(
                    f"slip at {t0:g} s: foot {leg} is not planted from {t0:g} to "
                    f"{t0 + SLIP_S:g} s (its {_kind} runs {a:g}-{b:g} s); slide it while it "
                    "stands")
        swing = next(((a, b) for kind, a, b in own if kind == "swing" and a >= t0), None)
        ramp_in = _min_jerk((t - t0) / SLIP_S)
        ramp_out = np.ones_like(t) if swing is None else 1.0 - _min_jerk(
            (t - swing[0]) / (swing[1] - swing[0]))
        s = ramp_in * ramp_out
        out[:, leg - 1, 0] += s * dx
        out[:, leg - 1, 1] += s * dy
    return out


def slip_truth(slip_list: tuple[tuple[float, int, float, float], ...], t0_s: float
               ) -> list[dict[str, float | int]]:
    """The slips for ``truth.json``: start and end (s on the joint-state clock: ``t0_s`` +
    time since the run start), leg, dx, dy and distance (m, {W})."""
    return [{"t_start": t0_s + t, "t_end": t0_s + t + SLIP_S, "leg": leg, "dx_m": dx,
             "dy_m": dy, "distance_m": float(np.hypot(dx, dy))}
            for t, leg, dx, dy in slip_list]
