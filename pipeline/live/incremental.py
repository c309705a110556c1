"""Torque ratios of the newest samples as they arrive: a sliding window through the estimator.

In: the trailing :class:`~pipeline.ingest.telemetry.Telemetry` of a log being recorded
(:class:`~pipeline.live.samples.LiveSamples`, the last ``window_s`` seconds), how many of its
rows are new, the robot, springs and payload. Out: :class:`LiveUpdate`: :class:`LiveRows` of
the new rows, and of the few seconds before them as re-estimated now. :class:`LiveRows`: their
times t (n,) s (header stamps), per-joint torque ratios |tau / tau_max| (n, J) with the
joints of legs not loaded (and invalid samples) NaN, the max ratio (n,) and critical joint
(n,) int over loaded legs (-1: none), and the loaded feet (n, L) bool.

One call of :func:`pipeline.estimate.estimate` per batch of new samples over the whole
window (thesis §7.2, eq. 7.1 with eq. 2.19: tau = tau_grav(q) - J^T F at the sagged pose of
the support plane's feet, spring-mass forces of ch. 2), batched over the window's samples:
the footfalls, support plane, sag and forces of the newest rows see the seconds before them,
as in the whole-log estimate. The newest rows have no samples after them: their smoothing
and the move boundaries are one-sided, so the live ratio of a sample can differ from the
final estimate's (:mod:`pipeline.live.final`) by the smoother's edge effect. The cost is
that of the window (about 0.1 s for 1000 samples of a 36-joint robot), not of the log.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np

from pipeline.errors import SwaylabError
from pipeline.estimate.api import MIN_SAMPLES, estimate
from pipeline.estimate.container import Estimate
from pipeline.ingest.telemetry import IngestMetadata, Telemetry
from pipeline.robot.model import Robot
from pipeline.statics.springs import Springs

WINDOW_S = 12.0
"""Seconds of samples each live estimate sees (longer than a step's shift + lift + swing +
plant, so the newest rows' footfalls are in it)."""
REVISE_S = 3.0
"""Seconds before the new rows whose revised ratios are handed on (:attr:`LiveUpdate.revised`):
longer than a plant, whose unloaded start the estimate sees only once the foot is down."""


@dataclass(frozen=True)
class LiveRows:
    """n new samples: t (n,) s; ratio (n, J) (NaN: leg not loaded or sample not valid);
    max_ratio (n,) (NaN: none); critical (n,) int (-1: none); loaded (n, L) bool."""

    t: np.ndarray
    ratio: np.ndarray
    max_ratio: np.ndarray
    critical: np.ndarray
    loaded: np.ndarray

    def __len__(self) -> int:
        return int(self.t.size)


@dataclass(frozen=True)
class LiveUpdate:
    """One update: ``new`` the rows not estimated before; ``revised`` the :data:`REVISE_S`
    seconds of rows before them, as this window estimates them now; ``settled`` the rows
    that left the revised span since the last update (their last estimate)."""

    new: LiveRows
    revised: LiveRows
    settled: LiveRows


def _rows(est: Estimate, rows: slice, leg_of_joint: np.ndarray) -> LiveRows:
    """:class:`LiveRows` of ``est``'s ``rows``."""
    loaded = np.asarray(est.in_contact[rows], bool)
    valid = np.asarray(est.valid[rows], bool)
    joint_loaded = loaded[:, leg_of_joint] & valid[:, None]
    ratio = np.where(joint_loaded, np.asarray(est.tau_ratio[rows], float), np.nan)
    max_ratio = np.where(valid, np.asarray(est.max_tau_ratio[rows], float), np.nan)
    critical = np.where(valid, np.asarray(est.critical_joint[rows], int), -1)
    return LiveRows(np.asarray(est.t[rows], float), ratio, max_ratio, critical, loaded)


class LiveEstimator:
    """The estimator over a sliding window (module docstring); ``last_error``: why the
    newest window could not be estimated (None when it was)."""

    def __init__(self, robot: Robot, springs: Springs | None, payload_kg: float) -> None:
        self.robot, self.springs, self.payload_kg = robot, springs, payload_kg
        self.last_error: str | None = None
        self.settled_t = -np.inf

    def warm_up(self) -> None:
        """One estimate of the robot standing still in its ``[stand]`` pose (1 s at 100 Hz,
        no IMU), so that the first live window does not pay the estimator's first-call
        costs (lazy imports, caches) while the recorder is writing."""
        n, j = 100, self.robot.n_joints
        stamp = np.arange(n, dtype=np.int64) * 10_000_000
        q = np.tile(np.asarray(self.robot.stand_q_rad, float), (n, 1))
        nan3 = np.full((n, 3), np.nan)
        meta = IngestMetadata(source="warm-up", format="none", topics={},
                              joint_names=tuple(self.robot.joint_names))
        tel = Telemetry((stamp * 1e-9).astype(np.float64), stamp,
                        tuple(self.robot.joint_names), q, np.zeros((n, j)), np.zeros((n, j)),
                        np.full((n, 4), np.nan), nan3, nan3.copy(), {}, {}, meta)
        with contextlib.suppress(SwaylabError):
            self.update(tel, 1)

    def update(self, window: Telemetry, n_new: int) -> LiveUpdate | None:
        """The estimate of ``window``'s last ``n_new`` rows and the revised ones before them
        (None while the window is shorter than the estimator's minimum, or when it cannot be
        estimated: ``last_error``)."""
        n = len(window)
        if n < MIN_SAMPLES or n_new <= 0:
            return None
        try:
            est = estimate(window, self.robot, springs=self.springs, payload_kg=self.payload_kg,
                           judge_sensors=False, learn_ground=False)
            self.last_error = None
        except SwaylabError as err:
            self.last_error = str(err)
            return None
        a = n - min(n_new, n)
        t = np.asarray(est.t, float)
        r = int(np.searchsorted(t, t[a] - REVISE_S))
        s = min(int(np.searchsorted(t, self.settled_t, "right")), r)
        if r > s:
            self.settled_t = float(t[r - 1])
        legs = self.robot.leg_of_joint
        return LiveUpdate(_rows(est, slice(a, n), legs), _rows(est, slice(r, a), legs),
                          _rows(est, slice(s, r), legs))
