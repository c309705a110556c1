"""The output of the estimate stage: :class:`Estimate`, its moves and its steps.

In: arrays computed by :func:`pipeline.estimate.estimate`. Out: plain frozen containers, one
row per joint-state sample (the ingest ``Telemetry`` clock), read by calibration, the report
and the exporters, written by :mod:`pipeline.estimate.files`.

Frames and units (docs/conventions.md): {W} world, z up, origin on the ground under the
chassis centre at the first sample (before sag), x along the initial heading given by the
IMU (or the initial body x without IMU); {R} the robot frame. SI units; quaternions x y z w.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.estimate.torque_sensors import NOT_JUDGED_DEFAULT_SPRINGS
from pipeline.fileio.jsonsafe import json_safe
from pipeline.fileio.springs_file import springs_to_json
from pipeline.statics.springs import Springs


@dataclass(frozen=True)
class EstimatedMove:
    """One move found in the data.

    index: 0-based order in the log. kind: ``lift``, ``swing``, ``plant`` or ``shift``.
    leg: 1-based leg (0 for a shift). step: the step it belongs to (1.. ; a shift belongs to
    the step whose lift follows it; a trailing shift to the last step).
    t_start, t_end: s on the ``t`` clock. peak_tau_ratio / critical_joint: the largest modelled
    torque ratio over loaded-leg joints during the move and that joint's name;
    *_measured: the same from the bias-corrected torque sensors.
    """

    index: int
    kind: str
    leg: int
    step: int
    t_start: float
    t_end: float
    peak_tau_ratio: float
    critical_joint: str
    peak_tau_ratio_measured: float
    critical_joint_measured: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return json_safe(dict(self.__dict__))


@dataclass(frozen=True)
class EstimatedStep:
    """One step: a leg's lift, swing and plant with the body shift before it (if any).

    step: 1-based. leg: 1-based. t_start, t_end: s (shift start or lift start .. plant end).
    peak_tau_ratio / critical_joint (+ _measured): over the whole step, as for moves.
    lift_contact_world_m (3,): where the foot left the ground, {W}, m (before sag).
    plant_contact_world_m (3,): where it was set down, {W}, m. base_pose_at_lift (7,):
    the sagged body pose when the lift began, {W}.
    """

    step: int
    leg: int
    t_start: float
    t_end: float
    peak_tau_ratio: float
    critical_joint: str
    peak_tau_ratio_measured: float
    critical_joint_measured: str
    lift_contact_world_m: np.ndarray
    plant_contact_world_m: np.ndarray
    base_pose_at_lift: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict (arrays as lists)."""
        d = dict(self.__dict__)
        for k in ("lift_contact_world_m", "plant_contact_world_m", "base_pose_at_lift"):
            d[k] = np.asarray(d[k], dtype=float).tolist()
        return json_safe(d)


@dataclass(frozen=True)
class EstimatedFootfall:
    """One footfall: a stance of one foot, from touchdown to lift-off.

    leg: 1-based. step: the step whose plant made it (0: the first stance, on the ground
    when the log began). t_down, t_up: s on the ``t`` clock (the first and last sample of the
    stance). ground_z_m: height of the ground under the tire in {W}, m (z = 0 on the level
    plane through the first stance), measured when the foot took load; ground_z_sigma_m its
    1-sigma, m. x_m, y_m: where the tire stood in {W}, m (before sag, at touchdown).
    k_zz, k_zz_sigma: its effective vertical stiffness (tire and ground in series) learned
    while walking and its 1-sigma, N/m (NaN: not learned); ground: ``normal``, ``soft``,
    ``hard`` or ``unknown`` (:mod:`pipeline.estimate.stiffness`). Columns of
    ``footfalls.csv`` are these fields in order: a field added here becomes a column and a
    JSON key with no other change.
    """

    leg: int
    step: int
    t_down: float
    t_up: float
    ground_z_m: float
    ground_z_sigma_m: float
    x_m: float = float("nan")
    y_m: float = float("nan")
    k_zz: float = float("nan")
    k_zz_sigma: float = float("nan")
    ground: str = "unknown"

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return json_safe(dict(self.__dict__))


@dataclass(frozen=True)
class EstimatedSlip:
    """One slide of a loaded foot (:mod:`pipeline.estimate.slip`): leg (1-based), t_start /
    t_end (s on the ``t`` clock: its own motion in {R} while planted), distance_m and its
    components dx_m, dy_m in {W} (m), threshold_m it was judged against (m)."""

    leg: int
    t_start: float
    t_end: float
    distance_m: float
    dx_m: float
    dy_m: float
    threshold_m: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return json_safe(dict(self.__dict__))


@dataclass(frozen=True)
class EstimatedSegment:
    """One continuous walk of a log (a log may hold several, with the robot moved between
    them): index 0.., t_start, t_end (s on the ``t`` clock, first and last sample), why it
    began (``reason``: "start of the log", or what showed the robot was moved), its steps
    (``first_step`` .. ``first_step + n_steps - 1`` of the log's numbering; n_steps 0: the
    walk holds a stance only) and, for a segment after the first, ``joint_jump_deg`` /
    ``heading_jump_deg``: how far the joints and the IMU heading jumped across its start,
    and ``gap_s``: the time without data before it; ``initial_contacts_world_m`` (L lists of
    3) its first stance's contact points, {W}, m; ``terrain`` the ground it stood on (level or
a slope, how uneven, and the evidence: :func:`pipeline.estimate.terrain.terrain_record`, rad
and m; None when not known). Each segment has its own {W} (origin under
    the chassis centre at its first sample)."""

    index: int
    t_start: float
    t_end: float
    reason: str
    first_step: int
    n_steps: int
    joint_jump_deg: float | None = None
    heading_jump_deg: float | None = None
    gap_s: float | None = None
    initial_contacts_world_m: list[list[float]] | None = None
    terrain: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return json_safe(dict(self.__dict__))


@dataclass(frozen=True, eq=False)
class Estimate:
    """What every joint carried at every sample, and what its torque sensor said.

    N samples (the joint-state clock), J joints (robot order), L legs. Arrays:

    t : (N,) s, joint-state header stamps (the truth sidecar's clock).
    base_pose : (N, 7) sagged body pose x y z qx qy qz qw of {R} in {W}, m.
    base_pose_presag : (N, 7) the kinematic pose before sag (planted tire bottoms on their
        footfalls' ground heights, z = 0 on flat ground).
    q : (N, J) rad, joint angles used (encoder readings, smoothed over ``SMOOTH_WINDOW_S``).
    forces : (N, L, 3) spring-mass ground reaction on each foot, {W}, N (thesis 2.2.2).
    forces_pinv : (N, L, 3) zero-interaction (pseudo-inverse) forces on the same loaded
        feet, {W}, N (thesis 2.2.1).
    in_contact : (N, L) bool, feet bearing load (spring model with eq. 2.10's lift heights).
    lift_m : (N, L) clearance of each tire bottom over its own ground before sag, m
        (0 for a planted foot).
    tau : (N, J) N m, tau = tau_grav - J^T F at the sagged pose (the motor torque holding it).
    tau_ratio : (N, J) |tau / tau_max|. max_tau_ratio : (N,) over loaded-leg joints.
    critical_joint : (N,) int, column of that joint (-1 where not valid).
    tau_measured : (N, J) N m, effort minus ``effort_bias``.
    tau_ratio_measured : (N, J); max_tau_ratio_measured : (N,) over loaded-leg joints.
    effort_bias : (J,) N m, per-joint sensor bias from the still periods;
    effort_bias_sigma : (J,) its standard error, N m.
    valid : (N,) bool; False where fewer than three feet could be resolved or the spring
        model has no statically stable solution (forces, tau, ratios are NaN there).
    tilt_disagreement_rad : (N,) angle between the kinematic and the IMU body z axes, rad
        (NaN without IMU and on samples that are not valid). tilt_flagged : (N,) bool,
        beyond its noise (4.5 sigma of its own scatter, at least 0.03 deg).
    still : (N,) bool, samples in still periods (used for the bias).
    attitude_from_imu : (N,) bool, samples whose body tilt is the IMU's (the planted feet
        were not coplanar: uneven ground), not the support plane's.
    footfalls: every stance of every foot with its ground height (:class:`EstimatedFootfall`).
    slips: every slide of a loaded foot (:class:`EstimatedSlip`).
    segments: the continuous walks of the log (:class:`EstimatedSegment`; one for a whole
    log), each estimated on its own.
    joint_names, moves, steps, initial_contacts_world_m (L, 3) m {W}, springs (the Springs
    used), springs_source ("default 4 kgf/mm" or the file), payload_kg,
    payload_xyz_m ((3,) in {R} or None: at the chassis centre of mass), flagged_sensors
    (list of {joint, reason, ...}), sensors_judged (False on default springs: only a stuck
    sensor is flagged, :mod:`pipeline.estimate.torque_sensors`), warnings (list of str,
    ingest's included), ingest
    (``IngestMetadata.to_dict()``), attitude_source ("kinematics+imu" or "kinematics only"),
    yaw_drift_rad_s (gyro z bias estimated by the Kalman smoother, or None), noise (the
    log's measured sensor noise, resolution, rate, gaps and the thresholds derived from them:
    ``pipeline.estimate.noise.LogNoise.to_dict``), imu_mounting ({rotvec_rad, source: given
    / log / none, ...}: the IMU's mounting in {R} that was applied), robot (the robot it was
    estimated for: :func:`pipeline.robot.identity.robot_identity`; empty when not known).
    """

    t: np.ndarray
    base_pose: np.ndarray
    base_pose_presag: np.ndarray
    q: np.ndarray
    forces: np.ndarray
    forces_pinv: np.ndarray
    in_contact: np.ndarray
    lift_m: np.ndarray
    tau: np.ndarray
    tau_ratio: np.ndarray
    max_tau_ratio: np.ndarray
    critical_joint: np.ndarray
    tau_measured: np.ndarray
    tau_ratio_measured: np.ndarray
    max_tau_ratio_measured: np.ndarray
    effort_bias: np.ndarray
    effort_bias_sigma: np.ndarray
    valid: np.ndarray
    tilt_disagreement_rad: np.ndarray
    tilt_flagged: np.ndarray
    still: np.ndarray
    joint_names: tuple[str, ...]
    moves: tuple[EstimatedMove, ...]
    steps: tuple[EstimatedStep, ...]
    initial_contacts_world_m: np.ndarray
    springs: Springs
    springs_source: str
    payload_kg: float
    payload_xyz_m: np.ndarray | None = None
    flagged_sensors: list[dict[str, Any]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    ingest: dict[str, Any] = field(default_factory=dict)
    attitude_source: str = "kinematics+imu"
    yaw_drift_rad_s: float | None = None
    attitude_from_imu: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    sensors_judged: bool = True
    noise: dict[str, Any] = field(default_factory=dict)
    imu_mounting: dict[str, Any] = field(default_factory=dict)
    footfalls: tuple[EstimatedFootfall, ...] = ()
    segments: tuple[EstimatedSegment, ...] = ()
    slips: tuple[EstimatedSlip, ...] = ()
    robot: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.t.size)

    def to_dict(self) -> dict[str, Any]:
        """The JSON summary (``estimate.json``): springs, payload, bias table with sigma,
        flags, warnings, moves, steps, counts, version. No per-sample arrays."""
        from pipeline import __version__

        valid = self.valid
        peak = np.where(valid, self.max_tau_ratio, -np.inf)
        i_peak = int(np.argmax(peak)) if valid.any() else -1
        return json_safe({
            "swaylab_version": __version__,
            "robot": dict(self.robot) or None,
            "n_samples": len(self),
            "t_start": float(self.t[0]) if len(self) else None,
            "t_end": float(self.t[-1]) if len(self) else None,
            "joint_names": list(self.joint_names),
            "springs": springs_to_json(self.springs),
            "springs_source": self.springs_source,
            "payload_kg": self.payload_kg,
            "payload_xyz_m": None if self.payload_xyz_m is None else
            np.asarray(self.payload_xyz_m, float).tolist(),
            "attitude_source": self.attitude_source,
            "yaw_drift_rad_s": self.yaw_drift_rad_s,
            "effort_bias": [
                {"joint": name, "bias_nm": float(b), "sigma_nm": float(s)}
                for name, b, s in zip(self.joint_names, self.effort_bias,
                                      self.effort_bias_sigma, strict=True)],
            "flagged_sensors": self.flagged_sensors,
            "sensors_judged": self.sensors_judged,
            "sensor_judgement": "judged" if self.sensors_judged else NOT_JUDGED_DEFAULT_SPRINGS,
            "valid_samples": int(valid.sum()),
            "invalid_samples": int((~valid).sum()),
            "still_samples": int(self.still.sum()),
            "tilt_flagged_samples": int(self.tilt_flagged.sum()),
            "peak_tau_ratio": float(peak[i_peak]) if i_peak >= 0 else None,
            "peak_t": float(self.t[i_peak]) if i_peak >= 0 else None,
            "peak_critical_joint": (self.joint_names[int(self.critical_joint[i_peak])]
                                    if i_peak >= 0 else None),
            "initial_contacts_world_m": np.asarray(self.initial_contacts_world_m).tolist(),
            "moves": [m.to_dict() for m in self.moves],
            "steps": [s.to_dict() for s in self.steps],
            "footfalls": [f.to_dict() for f in self.footfalls],
            "segments": [g.to_dict() for g in self.segments],
            "slips": [s.to_dict() for s in self.slips],
            "warnings": list(self.warnings),
            "ingest": self.ingest,
            "noise": self.noise,
            "imu_mounting": self.imu_mounting,
        })
