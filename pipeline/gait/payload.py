"""Payload capacity: the largest mass at the chassis for which a gait stays below saturation.

In: a robot (without payload), a :class:`~pipeline.gait.predict.Scenario` and one approach name
(or any function peak(payload kg), :func:`capacity_search`, e.g. over logged footfalls).
Out: :class:`Capacity` -- the payload (kg) at which the approach's peak torque ratio over the
whole gait reaches 1.0 (re-planning and re-optimising at every trial payload), found by the
secant method on peak(m) - 1, which is close to linear in m (forces scale with the weight).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pipeline.gait.predict import Scenario, predict
from pipeline.robot.model import Robot

GRAVITY_M_S2 = 9.81
TOL_RATIO = 1e-3
MAX_EVALS = 8
MAX_PAYLOAD_KG = 5000.0


@dataclass(frozen=True)
class Capacity:
    """approach; payload_kg at peak = 1 (0 if saturated without payload); peak_at_capacity;
    evaluations: (payload kg, peak) pairs tried; converged."""

    approach: str
    payload_kg: float
    peak_at_capacity: float
    evaluations: tuple[tuple[float, float], ...]
    converged: bool


def payload_capacity(robot: Robot, scenario: Scenario, approach: str) -> Capacity:
    """Secant search of peak(payload) = 1 for ``approach`` of ``scenario`` (module
    docstring); ``robot`` without payload."""
    def peak(m: float) -> float:
        sc = dataclasses.replace(scenario, payload_kg=m, approaches=(approach,),
                                 with_tolerances=False)
        return predict(robot, sc).approaches[approach].peak

    return capacity_search(approach, peak, robot.weight_n)


def capacity_search(approach: str, peak: Callable[[float], float], weight_n: float) -> Capacity:
    """Secant search of ``peak(payload_kg) = 1`` from payload 0 (module docstring);
    ``weight_n`` the robot's weight without payload (N), for the first secant step."""
    evals: list[tuple[float, float]] = []
    m0, p0 = 0.0, peak(0.0)
    evals.append((m0, p0))
    if not np.isfinite(p0):
        return Capacity(approach, float("nan"), p0, tuple(evals), False)
    if p0 >= 1.0:
        return Capacity(approach, 0.0, p0, tuple(evals), True)
    slope = p0 * GRAVITY_M_S2 / weight_n  # peak roughly proportional to the weight
    m1 = min(MAX_PAYLOAD_KG, (1.0 - p0) / slope)
    p1 = peak(m1)
    evals.append((m1, p1))
    converged = abs(p1 - 1.0) < TOL_RATIO
    while not converged and len(evals) < MAX_EVALS and np.isfinite(p1):
        if p1 == p0:
            break
        m2 = min(MAX_PAYLOAD_KG, max(0.0, m1 + (1.0 - p1) * (m1 - m0) / (p1 - p0)))
        m0, p0 = m1, p1
        m1, p1 = m2, peak(m2)
        evals.append((m1, p1))
        converged = abs(p1 - 1.0) < TOL_RATIO
    best = min((e for e in evals if e[1] <= 1.0), key=lambda e: 1.0 - e[1], default=(0.0, p0))
    return Capacity(approach, best[0] if not converged else m1,
                    best[1] if not converged else p1, tuple(evals), converged)
