"""Simulation settings: rates, clocks, move timing and every sensor-noise level, in one place.

In: keyword values (SI units, except the documented degree-valued noise levels that users
type). Out: a validated, frozen :class:`SimulationConfig` whose :meth:`~SimulationConfig.to_dict`
goes into the truth sidecar (``truth.json["config"]``).

Noise levels are standard deviations of zero-mean Gaussian noise unless named otherwise.
The defaults are those of a field-grade sensor suite: encoders ~0.01 deg, IMU attitude
~0.05 deg with slow yaw drift, torque bias up to +-10 % of tau_max per joint, laser corner
heights ~1 mm.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

from pipeline.simulate.errors import SimulationConfigError

T0_NS_DEFAULT = 1_700_000_000_000_000_000
"""First joint-state header stamp (a 2023 epoch, ns): realistic magnitudes for float seconds."""

_SIGNED = ("yaw_drift_deg_s", "imu_mount_roll_deg", "imu_mount_pitch_deg", "imu_mount_yaw_deg")
_LATER_OPTIONS = ("range_shared_stamp", "imu_mount_roll_deg", "imu_mount_pitch_deg",
                  "imu_mount_yaw_deg", "encoder_offset_deg", "joint_gaps_s", "imu_gaps_s",
                  "soft_patches", "slips", "sag_compensation")
"""Options added after the sample logs were made: written to the sidecar only when set, so
the shipped logs' truth.json stays byte-identical."""
_POSITIVE = ("joint_rate_hz", "imu_rate_hz", "range_rate_hz", "lift_s", "swing_s", "plant_s",
             "shift_s")


@dataclass(frozen=True)
class SimulationConfig:
    """Every knob of one simulated run (all times in s, rates in Hz).

    Clocks (``pipeline.simulate.timing``):
        joint_rate_hz: joint-state rate (the truth clock). joint_jitter_s: std of the sample
        instants about the nominal grid. latency_s / latency_jitter_s: recorder delay (log time
        minus header stamp) = latency_s + Exponential(latency_jitter_s).
        imu_rate_hz: IMU rate. imu_offset_s: IMU clock minus joint-state clock at the start.
        imu_skew_ppm: IMU clock rate error (parts per million). imu_jitter_s: std of the IMU
        stamping jitter. t0_ns: first joint-state stamp.
    Moves (``pipeline.simulate.trajectory``): duration of each move kind, hold_s still time
        after every move, initial_hold_s / final_hold_s before the first / after the last move,
        calibration_hold_s hold of every calibration pose.
    Sensors (``pipeline.simulate.sensors``):
        encoder_noise_deg, velocity_noise_deg_s: joint encoders.
        torque_bias_frac: per-joint bias drawn uniformly in +-frac * tau_max.
        torque_noise_frac: torque noise std as a fraction of tau_max.
        imu_noise_deg: attitude noise per axis. yaw_drift_deg_s: slow yaw drift rate (the
        gyro's z bias; the reported yaw drifts by this rate times the elapsed time).
        gyro_noise_deg_s, accel_noise_m_s2: gyro and accelerometer noise.
        laser_noise_m: corner-height lasers. compression_noise_m: tire compression sensors.
        range_rate_hz: rate of the calibration Range readings while the robot holds still.
        range_shared_stamp: every sensor of a Range round carries the round's one header
        stamp (one device reading six lasers at once), told apart only by frame_id; default
        False: the sensors of a round are stamped 1 ms apart.
        imu_mount_roll_deg, imu_mount_pitch_deg, imu_mount_yaw_deg: the IMU's mounting
        rotation in {R} (extrinsic x-y-z angles): the attitude reported is that of the IMU
        frame, R M (default 0: aligned with {R}).
        encoder_offset_deg: every encoder's constant zero offset, +-this with a random sign
        per joint (a joint calibrated off by that much; default 0).
        ranges: write corner-height and tire-compression topics (None: only for calibration).
        *_resolution: quantisation step of each reading (encoder ticks, ADC steps; 0 = none).
        The defaults are powers of two, far below the noise (they add < 0.1 % to its std),
        so the logged float64 values carry few significant bits and compress well.
    Gaps (``pipeline.simulate.timing``): joint_gaps_s, imu_gaps_s: (start, duration) pairs,
        s since the run start, in which the joint states / the IMU publish nothing (a
        dropped link, a recorder stall); the truth keeps only the logged joint-state samples.
    Ground (``pipeline.simulate.soft_ground``, ``pipeline.simulate.slip``): soft_patches:
        (x_m, y_m, radius_m, factor) discs of {W} where a foot's vertical spring is factor x
        the tire's; slips: (t_s, leg, dx_m, dy_m): at t_s since the run start the planted
        foot leg slides by (dx, dy) m in {W} over 0.5 s.
    strict_continuity: refuse a plan whose executed joint path jumps (an IK branch switch)
        instead of recording the jumps in ``truth.json["ik_branch_switches"]``.
    seed: seeds every random draw (numpy SeedSequence, one child stream per component).
    """

    seed: int = 0
    joint_rate_hz: float = 50.0
    joint_jitter_s: float = 2e-4
    latency_s: float = 3e-3
    latency_jitter_s: float = 1e-3
    imu_rate_hz: float = 100.0
    imu_offset_s: float = 0.0137
    imu_skew_ppm: float = 40.0
    imu_jitter_s: float = 1e-4
    t0_ns: int = T0_NS_DEFAULT
    lift_s: float = 1.0
    swing_s: float = 1.6
    plant_s: float = 1.0
    shift_s: float = 2.0
    hold_s: float = 0.4
    initial_hold_s: float = 2.0
    final_hold_s: float = 2.0
    calibration_hold_s: float = 2.0
    encoder_noise_deg: float = 0.01
    velocity_noise_deg_s: float = 0.05
    torque_bias_frac: float = 0.10
    torque_noise_frac: float = 0.01
    imu_noise_deg: float = 0.05
    yaw_drift_deg_s: float = 0.003
    gyro_noise_deg_s: float = 0.02
    accel_noise_m_s2: float = 0.02
    laser_noise_m: float = 0.001
    compression_noise_m: float = 0.0005
    range_rate_hz: float = 5.0
    encoder_resolution_rad: float = 2.0**-16
    velocity_resolution_rad_s: float = 2.0**-14
    torque_resolution_nm: float = 2.0**-2
    quaternion_resolution: float = 2.0**-20
    gyro_resolution_rad_s: float = 2.0**-16
    accel_resolution_m_s2: float = 2.0**-12
    ranges: bool | None = None
    strict_continuity: bool = False
    range_shared_stamp: bool = False
    imu_mount_roll_deg: float = 0.0
    imu_mount_pitch_deg: float = 0.0
    imu_mount_yaw_deg: float = 0.0
    encoder_offset_deg: float = 0.0
    joint_gaps_s: tuple[tuple[float, float], ...] = ()
    imu_gaps_s: tuple[tuple[float, float], ...] = ()
    soft_patches: tuple[tuple[float, float, float, float], ...] = ()
    slips: tuple[tuple[float, int, float, float], ...] = ()
    sag_compensation: bool = False
    """Execute the sag-compensating gait (thesis §7.4): at every sample the joints are solved
    from the commanded pose whose pose after sag is the plan's (the chassis held at its
    commanded height and attitude, :mod:`pipeline.gait.sagcomp`)."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("seed", "t0_ns"):
                if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                    raise SimulationConfigError(f"{f.name} must be an integer >= 0, got {value!r}")
                continue
            if f.name == "ranges":
                if value is not None and not isinstance(value, bool):
                    raise SimulationConfigError("ranges must be True, False or None")
                continue
            if f.name in ("strict_continuity", "range_shared_stamp", "sag_compensation"):
                if not isinstance(value, bool):
                    raise SimulationConfigError(f"{f.name} must be True or False")
                continue
            if f.name in ("soft_patches", "slips"):
                object.__setattr__(self, f.name, _ground_option(f.name, value))
                continue
            if f.name in ("joint_gaps_s", "imu_gaps_s"):
                object.__setattr__(self, f.name, _gaps(f.name, value))
                continue
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise SimulationConfigError(f"{f.name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise SimulationConfigError(f"{f.name} must be finite, got {value!r}")
            if f.name in _POSITIVE and value <= 0:
                raise SimulationConfigError(f"{f.name} must be > 0, got {value!r}")
            if f.name not in _SIGNED and value < 0:
                raise SimulationConfigError(f"{f.name} must be >= 0, got {value!r}")
        if self.joint_jitter_s * 6 >= 1.0 / self.joint_rate_hz:
            raise SimulationConfigError(
                "joint_jitter_s is too large for joint_rate_hz: keep 6 x jitter below one period"
            )
        if self.imu_jitter_s * 6 >= 1.0 / self.imu_rate_hz:
            raise SimulationConfigError(
                "imu_jitter_s is too large for imu_rate_hz: keep 6 x jitter below one period"
            )
        if self.t0_ns < (2 * abs(self.imu_offset_s) + 3.0 / self.imu_rate_hz) * 1e9:
            raise SimulationConfigError(
                "t0_ns is too small: the IMU samples before the first joint state need "
                "non-negative stamps (use t0_ns > 2 |imu_offset_s| + 3 IMU periods)"
            )

    def move_duration_s(self, kind: str) -> float:
        """Duration of one move of ``kind`` (lift, swing, plant, shift), s."""
        try:
            return float(getattr(self, f"{kind}_s"))
        except AttributeError as err:
            raise SimulationConfigError(f"unknown move kind {kind!r}") from err

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict of every field (the later options only when not at their default)."""
        out = asdict(self)
        for name in _LATER_OPTIONS:
            if out[name] == getattr(SimulationConfig, name):
                del out[name]
            elif name.endswith("_gaps_s") or name in ("soft_patches", "slips"):
                out[name] = [list(g) for g in out[name]]
        return out


def _gaps(name: str, value: Any) -> tuple[tuple[float, float], ...]:
    """Validated (start, duration) pairs, s: start >= 0, duration > 0, finite."""
    try:
        pairs = tuple((float(a), float(d)) for a, d in value)
    except (TypeError, ValueError) as err:
        raise SimulationConfigError(f"{name} must be (start_s, duration_s) pairs, got "
                                    f"{value!r}") from err
    for a, d in pairs:
        if not (math.isfinite(a) and math.isfinite(d) and a >= 0 and d > 0):
            raise SimulationConfigError(f"{name}: a gap needs start >= 0 and duration > 0 s, "
                                        f"got ({a:g}, {d:g})")
    return pairs


def _ground_option(name: str, value: Any) -> tuple[Any, ...]:
    """The validated soft patches or slips (the ground modules check them; none needs no
    check, so ``swaylab simulate --help`` imports no numerical stack)."""
    if isinstance(value, tuple | list) and not value:
        return ()
    from pipeline.simulate.slip import slips
    from pipeline.simulate.soft_ground import soft_patches

    return soft_patches(value) if name == "soft_patches" else slips(value)
