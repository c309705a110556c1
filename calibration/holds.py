"""Still holds of a calibration run and every sensor averaged over each hold.

In: a :class:`~pipeline.ingest.telemetry.Telemetry` (joint-state clock) and a
:class:`~calibration.rig.Rig`. Out: :class:`HoldData` -- per hold the mean joint angles, the
mean IMU up vector, the mean corner height and tire compression of every sensor, each with
its standard error -- plus the readings that were refused.

Holds are the still periods of :func:`pipeline.estimate.still.still_periods` (joints and
body rates at rest for at least ``min_hold_s``; its centred test window already trims the
settling ends). A sensor's noise is pooled over all holds (the within-hold scatter of every
hold, n_h - 1 degrees of freedom each), so a hold with a handful of laser readings still
gets an honest standard error sigma / sqrt(n_h). The IMU attitude becomes the up vector
R^T e_z in the IMU frame (yaw and its drift drop out: thesis 2.5's tilt measurement).
Readings outside the rig's plausible range are refused and counted per sensor.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from calibration.errors import NoHoldsError
from calibration.rig import Rig
from pipeline.estimate.still import MIN_DURATION_S, still_periods
from pipeline.ingest.telemetry import RangeSeries, Telemetry

MIN_READINGS = 2
"""Fewest readings of a sensor in a hold for its hold mean to be used."""


@dataclass(frozen=True)
class SensorBlock:
    """One kind of sensor over H holds and S sensors.

    ids : (S,) sensor numbers (corner k, tire k, or 1..3 for the up-vector axes x, y, z).
    mean : (H, S) hold means (NaN without enough readings). n : (H, S) readings used.
    sigma : (S,) pooled per-reading noise std. sem : (H, S) standard error of each mean.
    refused : sensor id -> readings outside the plausible range.
    """

    ids: tuple[int, ...]
    mean: np.ndarray
    n: np.ndarray
    sigma: np.ndarray
    sem: np.ndarray
    refused: dict[int, int] = field(default_factory=dict)

    @property
    def available(self) -> bool:
        """Whether any hold has a usable mean."""
        return bool(np.isfinite(self.mean).any())


@dataclass(frozen=True)
class HoldData:
    """Hold-averaged data of a calibration run.

    t_start, t_end : (H,) s on the joint-state clock. n_samples : (H,) joint-state samples.
    q_rad : (H, J) mean joint angles. corner, tire, up : :class:`SensorBlock` (the up block
    has ids 1, 2, 3 for the x, y, z components of the IMU up vector). warnings : list.
    """

    t_start: np.ndarray
    t_end: np.ndarray
    n_samples: np.ndarray
    q_rad: np.ndarray
    corner: SensorBlock
    tire: SensorBlock
    up: SensorBlock
    warnings: list[str] = field(default_factory=list)

    @property
    def n_holds(self) -> int:
        """H."""
        return int(self.t_start.size)

    def records(self) -> list[dict[str, float | int]]:
        """One ``{index, t_start, t_end, n_samples}`` per hold (the contract's ``holds``)."""
        return [{"index": i, "t_start": float(a), "t_end": float(b), "n_samples": int(n)}
                for i, (a, b, n) in enumerate(zip(self.t_start, self.t_end, self.n_samples,
                                                  strict=True))]


def _pooled(values: np.ndarray, hold: np.ndarray, n_holds: int
            ) -> tuple[np.ndarray, np.ndarray, float, int]:
    """Means (H,), counts (H,), pooled std and its degrees of freedom of readings (K,)
    assigned to holds ``hold`` (K,) (-1: outside every hold)."""
    inside = hold >= 0
    h, v = hold[inside], values[inside]
    n = np.bincount(h, minlength=n_holds).astype(float)
    s = np.bincount(h, weights=v, minlength=n_holds)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = s / n
    dev = v - mean[h]
    ss = np.bincount(h, weights=dev * dev, minlength=n_holds)
    ok = n >= MIN_READINGS
    dof = int((n[ok] - 1).sum())
    sigma = float(np.sqrt(ss[ok].sum() / dof)) if dof > 0 else float("nan")
    mean = np.where(ok, mean, np.nan)
    return mean, n * ok, sigma, dof


def _assign(t: np.ndarray, t_start: np.ndarray, t_end: np.ndarray) -> np.ndarray:
    """Hold index (K,) of every time t (K,), -1 outside the holds (sorted, disjoint)."""
    k = np.searchsorted(t_start, t, side="right") - 1
    inside = (k >= 0) & (t <= t_end[np.clip(k, 0, None)])
    return np.where(inside, k, -1)


def _range_block(series: dict[int, RangeSeries], ids: tuple[int, ...], limits: tuple[float, float],
                 t_start: np.ndarray, t_end: np.ndarray, what: str, warnings: list[str]
                 ) -> SensorBlock:
    h = t_start.size
    mean = np.full((h, len(ids)), np.nan)
    n = np.zeros((h, len(ids)))
    sigma = np.full(len(ids), np.nan)
    refused: dict[int, int] = {}
    for j, sid in enumerate(ids):
        s = series.get(sid)
        if s is None or s.t.size == 0:
            continue
        hold = _assign(s.t, t_start, t_end)
        bad = (s.range_m < limits[0]) | (s.range_m > limits[1]) | ~np.isfinite(s.range_m)
        if bad.any():
            refused[sid] = int(bad.sum())
            warnings.append(f"{what} {sid}: {int(bad.sum())} of {s.t.size} readings outside "
                            f"the plausible range {limits[0]:g}..{limits[1]:g} m were refused")
        mean[:, j], n[:, j], sigma[j], _ = _pooled(s.range_m, np.where(bad, -1, hold), h)
    with np.errstate(invalid="ignore", divide="ignore"):
        sem = sigma[None, :] / np.sqrt(n)
    sem = np.where(n > 0, sem, np.nan)
    return SensorBlock(ids=ids, mean=mean, n=n, sigma=sigma, sem=sem, refused=refused)


def up_vectors(quat_xyzw: np.ndarray) -> np.ndarray:
    """(N, 3) up vector R^T e_z in the IMU frame of attitudes (N, 4) (x, y, z, w); NaN rows
    where the attitude is NaN."""
    ok = np.isfinite(quat_xyzw).all(axis=1)
    out = np.full((len(quat_xyzw), 3), np.nan)
    if ok.any():
        out[ok] = Rotation.from_quat(quat_xyzw[ok]).as_matrix()[:, 2, :]
    return out


def _up_block(tel: Telemetry, periods: list[tuple[int, int]]) -> SensorBlock:
    h = len(periods)
    up = up_vectors(tel.imu_quat_xyzw)
    hold = np.full(len(tel), -1)
    for k, (a, b) in enumerate(periods):  # one slice per hold
        hold[a:b] = k
    finite = np.isfinite(up).all(axis=1)
    hold = np.where(finite, hold, -1)
    mean = np.full((h, 3), np.nan)
    n = np.zeros((h, 3))
    sigma = np.full(3, np.nan)
    for axis in range(3):
        mean[:, axis], n[:, axis], sigma[axis], _ = _pooled(
            np.nan_to_num(up[:, axis]), hold, h)
    with np.errstate(invalid="ignore", divide="ignore"):
        sem = np.where(n > 0, sigma[None, :] / np.sqrt(n), np.nan)
    return SensorBlock(ids=(1, 2, 3), mean=mean, n=n, sigma=sigma, sem=sem)


def average_holds(tel: Telemetry, rig: Rig, *, min_hold_s: float = MIN_DURATION_S
                  ) -> HoldData:
    """Find the holds of ``tel`` and average every sensor over them (module docstring).

    Raises :class:`NoHoldsError` when no still period of ``min_hold_s`` exists.
    """
    gyro = tel.gyro if np.isfinite(tel.gyro).any() else None
    periods = still_periods(tel.t, tel.q, gyro, min_duration_s=min_hold_s)
    source = tel.metadata.source or "the log"
    if not periods:
        raise NoHoldsError(
            f"{source}: no still hold of at least {min_hold_s:g} s (joints and IMU rates at "
            "rest); a calibration run must hold each pose still for a second or more")
    spans = [(p.start_index, p.end_index) for p in periods]
    t_start = np.array([p.t_start for p in periods])
    t_end = np.array([p.t_end for p in periods])
    n_samples = np.array([b - a for a, b in spans])
    q = np.stack([tel.q[a:b].mean(axis=0) for a, b in spans])
    warnings: list[str] = []
    corner = _range_block(tel.corner_heights, rig.corner_ids, rig.corner_range_m, t_start,
                          t_end, "corner laser", warnings)
    tire = _range_block(tel.tire_compressions, rig.tire_ids, rig.tire_range_m, t_start, t_end,
                        "tire sensor", warnings)
    up = _up_block(tel, spans)
    return HoldData(t_start=t_start, t_end=t_end, n_samples=n_samples, q_rad=q, corner=corner,
                    tire=tire, up=up, warnings=warnings)
