"""``swaylab simulate``: a simulated field log of a walk or a calibration run, with its truth.

In: command-line options (gait, steps, springs, payload, noise levels, seed, format, output).
Out: the log at ``-o PATH`` (MCAP, ROS 1 bag or ROS 2 bag directory) and its ground-truth
sidecar ``NAME.truth.npz`` / ``NAME.truth.json`` beside it; progress lines on stderr.
The work is done by :mod:`pipeline.simulate`; this module only parses and reports.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from pipeline.cli.options import add_robot_argument, robot_from_args
from pipeline.errors import UsageError
from pipeline.logio.formats import FORMATS
from pipeline.simulate.config import SimulationConfig

GAITS: tuple[str, ...] = ("reference", "sway", "calibration")
"""``--gait`` choices: :data:`pipeline.simulate.plans.GAITS` (a test keeps them equal; this
copy spares ``--help`` the gait planner's imports). Likewise the three constants below."""
DEFAULT_STEPS = 8
"""= :data:`pipeline.simulate.plans.DEFAULT_STEPS`."""
TIRE_MODELS: tuple[str, ...] = ("pneumatic", "tweel")
"""= :data:`pipeline.simulate.springs_truth.TIRE_MODELS`."""
DEFAULT_SPREAD = 0.25
"""= :data:`pipeline.simulate.springs_truth.DEFAULT_SPREAD`."""
MAX_PAYLOAD_KG = 1000.0
MAX_STEPS = 34
"""Steps of the 5 m walk out face 1 (thesis §4.5.3)."""

EPILOG = """examples:
  swaylab simulate -o walk.mcap                       reference gait, first 8 steps, seed 0
  swaylab simulate --gait sway --steps 8 -o sway.mcap the sway gait over the same footfalls
  swaylab simulate --gait calibration -o cal.mcap     calibration poses with laser readings
  swaylab simulate --format ros1 -o walk.bag          the same walk as a ROS 1 bag
  swaylab simulate --format ros2 -o walk_ros2         ... as a ROS 2 bag directory (sqlite3)
  swaylab simulate --springs-model tweel --payload 200 --seed 3 -o heavy.mcap
  swaylab simulate --springs springs.toml --torque-bias-frac 0 -o clean.mcap
  swaylab simulate --steps 3 --encoder-bits 12 --noise-scale 5 -o rough.mcap
  swaylab simulate --steps 3 --imu-mount-deg 2,0,0 --joint-gap 14:1 --imu-gap 20:1 -o gaps.mcap
  swaylab simulate --steps 6 --soft-patch 0.9,-1.1,0.15,0.6 -o soft.mcap   soft ground
  swaylab simulate --steps 3 --slip 11,2,0.03,0 -o slip.mcap   foot 2 slides 30 mm at 11 s
  swaylab simulate --robot quadruped.toml --gait calibration -o quad_cal.mcap
  swaylab simulate --robot quadruped.toml --gait calibration --rig rig.toml -o quad_cal.mcap

The true springs are drawn per foot from the seed (pneumatic: 3-5 kgf/mm with the default
spread 0.25; another robot's around its robot file's [defaults] k_zz) unless --springs gives
them (the springs file swaylab calibrate writes; a JSON with k_xx, k_yy, k_zz per leg in N/m,
or a NAME.truth.json, is accepted too). Rerunning a command with the same seed writes
byte-identical files. Another robot's calibration routine starts from its [stand] pose
(body down/up, shifts, tilts, each foot lifted after the body moved over the others); its
lasers sit at the --rig corners (default: the robot file's rig, else one under each hip).
"""

_NOISE_FLAGS: tuple[tuple[str, str, str, float], ...] = (
    ("--encoder-noise-deg", "encoder_noise_deg", "joint encoder noise std, deg", 1.0),
    ("--imu-noise-deg", "imu_noise_deg", "IMU attitude noise std per axis, deg", 1.0),
    ("--yaw-drift-deg-s", "yaw_drift_deg_s", "IMU yaw drift rate, deg/s", 1.0),
    ("--gyro-noise-deg-s", "gyro_noise_deg_s", "gyro noise std, deg/s", 1.0),
    ("--accel-noise", "accel_noise_m_s2", "accelerometer noise std, m/s^2", 1.0),
    ("--torque-bias-frac", "torque_bias_frac",
     "per-joint torque bias bound, fraction of tau_max (bias ~ U(-f, f) tau_max)", 1.0),
    ("--torque-noise-frac", "torque_noise_frac", "torque noise std, fraction of tau_max", 1.0),
    ("--laser-noise-mm", "laser_noise_m", "corner-height laser noise std, mm", 1e-3),
    ("--compression-noise-mm", "compression_noise_m", "tire-compression noise std, mm", 1e-3),
    ("--imu-offset-s", "imu_offset_s", "IMU clock minus joint-state clock, s", 1.0),
    ("--joint-rate-hz", "joint_rate_hz", "joint-state rate, Hz", 1.0),
    ("--imu-rate-hz", "imu_rate_hz", "IMU rate, Hz", 1.0),
    ("--encoder-offset-deg", "encoder_offset_deg",
     "constant zero offset of every encoder, +-X deg with a random sign per joint", 1.0),
)
_SCALED = ("encoder_noise_deg", "velocity_noise_deg_s", "imu_noise_deg", "gyro_noise_deg_s",
           "accel_noise_m_s2")
"""The noise levels ``--noise-scale`` multiplies (those not given explicitly)."""


def register(subparsers: Any) -> None:
    """Add the ``simulate`` subcommand."""
    p = subparsers.add_parser(
        "simulate",
        help="simulate a walking test or calibration run: a field log plus its ground truth",
        description=(
            "Simulate ATHLETE (or the robot of --robot) executing the reference or sway gait "
            "(first N steps of the 5 m walk out face 1) or the spring-calibration routine on "
            "true tire springs, "
            "and write the sensor log (joint states 50 Hz, IMU 100 Hz on its own clock, "
            "calibration lasers) with a ground-truth sidecar NAME.truth.npz/.json."
        ),
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("-o", "--output", required=True, metavar="PATH",
                   help="log file (.mcap, .bag) or ROS 2 bag directory to create")
    p.add_argument("--format", default=None, metavar="FMT",
                   help=f"log format: {', '.join(FORMATS)} (default: ros1 for a .bag path, "
                        "else mcap)")
    p.add_argument("--overwrite", "--force", action="store_true", dest="overwrite",
                   help="replace the log and sidecar of an earlier swaylab simulate run at PATH "
                        "(never another file or directory)")
    p.add_argument("--gait", default="reference", metavar="GAIT",
                   help=f"what the robot does: {', '.join(GAITS)} (default reference)")
    p.add_argument("--steps", type=int, default=None, metavar="N",
                   help=f"number of gait steps of the walk (ATHLETE's: the 5 m walk out face "
                        f"1; another robot's: its planned crawl; default {DEFAULT_STEPS})")
    p.add_argument("--payload", type=float, default=0.0, metavar="KG",
                   help="payload on the chassis, kg (default 0)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--springs", type=Path, default=None, metavar="FILE",
                   help="true springs: the springs file swaylab calibrate writes (TOML; a "
                        "JSON with k_xx, k_yy, k_zz per leg in N/m accepted); default: drawn")
    p.add_argument("--springs-model", default="pneumatic", metavar="MODEL",
                   help=f"tire model of drawn springs: {', '.join(TIRE_MODELS)}")
    p.add_argument("--spring-spread", type=float, default=DEFAULT_SPREAD, metavar="FRAC",
                   help=f"per-foot relative spread of drawn springs (default {DEFAULT_SPREAD})")
    p.add_argument("--rig", type=Path, default=None, metavar="FILE",
                   help="rig TOML: where the calibration lasers sit, [corners] corner_k = "
                        "[x, y, z] in {R}, m, one per leg (default: the robot file's rig; "
                        "ATHLETE's hexagon corners; else one under each hip)")
    p.add_argument("--slope-deg", type=float, default=None, metavar="A",
                   help="walk on a plane inclined A deg (0..45), uphill --slope-heading-deg "
                        "(README \"Slopes\"; estimate it with swaylab estimate --ground slope)")
    p.add_argument("--slope-heading-deg", type=float, default=0.0, metavar="H",
                   help="uphill direction in {W}, deg from +x (default 0)")
    p.add_argument("--chassis", choices=("level", "parallel"), default="level",
                   help="on a slope keep the chassis level (default) or parallel to it")
    p.add_argument("--sag-compensation", action="store_true",
                   help="execute the sag-compensating gait: the planted legs hold the chassis "
                        "where the standing robot sagged to, levelling it once a lifted foot "
                        "has unloaded (thesis §7.3-7.4)")
    p.add_argument("--strict-continuity", action="store_true",
                   help="refuse a plan whose joint path jumps (an IK branch switch) instead of "
                        "recording the jumps in the truth sidecar")
    p.add_argument("--no-ranges", action="store_true",
                   help="omit the calibration laser topics (calibration gait)")
    for flag, field, text, _scale in _NOISE_FLAGS:
        p.add_argument(flag, type=float, default=None, metavar="X", dest=field,
                       help=f"{text} (default {_default_text(field)})")
    p.add_argument("--noise-scale", type=float, default=None, metavar="X",
                   help="multiply the encoder, velocity, IMU attitude, gyro and accelerometer "
                        "noise (those not given explicitly) by X (default 1)")
    p.add_argument("--encoder-bits", type=int, default=None, metavar="N",
                   help="encoder resolution: N-bit absolute encoders, quantum 2 pi / 2^N "
                        "(default: 2^-16 rad, far below the noise)")
    p.add_argument("--imu-mount-deg", default=None, metavar="R,P,Y",
                   help="IMU mounting rotation in the robot frame, deg (extrinsic x-y-z; "
                        "default 0,0,0)")
    p.add_argument("--joint-gap", action="append", default=[], metavar="START:DURATION",
                   help="no joint states from START for DURATION s (since the run start); "
                        "repeatable")
    p.add_argument("--imu-gap", action="append", default=[], metavar="START:DURATION",
                   help="no IMU messages from START for DURATION s; repeatable")
    p.add_argument("--soft-patch", action="append", default=[], metavar="X,Y,R,FACTOR",
                   help="a disc of soft ground at X, Y ({W}, m) of radius R m where a foot's "
                        "vertical spring is FACTOR (0-1] of its tire's; repeatable")
    p.add_argument("--slip", action="append", default=[], metavar="T,LEG,DX,DY",
                   help="at T s since the start the planted foot LEG slides by DX, DY m "
                        "({W}) over 0.5 s; repeatable")
    add_robot_argument(p)
    p.set_defaults(func=run)


def _numbers(flag: str, text: str, count: int, sep: str) -> list[float]:
    """``count`` finite numbers separated by ``sep`` in an option value (UsageError if not)."""
    parts = text.split(sep)
    try:
        values = [float(v) for v in parts]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise UsageError(f"{flag} {text!r}: give {count} numbers separated by {sep!r}")
    return values


def _slip(text: str) -> tuple[float, int, float, float]:
    """One --slip value: T,LEG,DX,DY with LEG a whole number (UsageError if not)."""
    t, leg, dx, dy = _numbers("--slip", text, 4, ",")
    if leg != int(leg) or leg < 1:
        raise UsageError(f"--slip {text!r}: LEG must be a leg number 1, 2, ...")
    return t, int(leg), dx, dy


def _default_text(field: str) -> str:
    value = getattr(SimulationConfig(), field)
    for _flag, name, _text, scale in _NOISE_FLAGS:
        if name == field:
            return f"{value / scale:g}"
    return str(value)


def _config(args: argparse.Namespace) -> SimulationConfig:
    kwargs: dict[str, Any] = {"seed": args.seed}
    if args.sag_compensation:
        kwargs["sag_compensation"] = True
    for _flag, field, _text, scale in _NOISE_FLAGS:
        value = getattr(args, field)
        if value is not None:
            kwargs[field] = value * scale
    if args.noise_scale is not None:
        if not (math.isfinite(args.noise_scale) and args.noise_scale >= 0):
            raise UsageError(f"--noise-scale {args.noise_scale:g}: a finite factor >= 0")
        for field in _SCALED:
            kwargs.setdefault(field, getattr(SimulationConfig, field) * args.noise_scale)
    if args.encoder_bits is not None:
        if not 4 <= args.encoder_bits <= 32:
            raise UsageError(f"--encoder-bits {args.encoder_bits}: give 4..32 bits")
        kwargs["encoder_resolution_rad"] = 2 * math.pi / 2 ** args.encoder_bits
    if args.imu_mount_deg is not None:
        r, p_, y = _numbers("--imu-mount-deg", args.imu_mount_deg, 3, ",")
        kwargs.update(imu_mount_roll_deg=r, imu_mount_pitch_deg=p_, imu_mount_yaw_deg=y)
    for flag, field, values in (("--joint-gap", "joint_gaps_s", args.joint_gap),
                                ("--imu-gap", "imu_gaps_s", args.imu_gap)):
        if values:
            kwargs[field] = tuple(tuple(_numbers(flag, v, 2, ":")) for v in values)
    if args.soft_patch:
        kwargs["soft_patches"] = tuple(tuple(_numbers("--soft-patch", v, 4, ","))
                                       for v in args.soft_patch)
    if args.slip:
        kwargs["slips"] = tuple(_slip(v) for v in args.slip)
    if args.no_ranges:
        kwargs["ranges"] = False
    if args.strict_continuity:
        kwargs["strict_continuity"] = True
    return SimulationConfig(**kwargs)


_SUFFIX_FORMATS = {".mcap": ("mcap",), ".bag": ("ros1",)}


def _format(fmt: str | None, out: Path) -> str:
    """The log format: given, or from the suffix; a suffix that contradicts it is refused."""
    if fmt is None:
        return "ros1" if out.suffix == ".bag" else "mcap"
    if fmt not in FORMATS:
        raise UsageError(f"unknown format {fmt!r}; use one of {', '.join(FORMATS)}")
    allowed = _SUFFIX_FORMATS.get(out.suffix)
    if allowed is not None and fmt not in allowed:
        raise UsageError(f"--format {fmt} does not fit the output name {out.name} "
                         f"({out.suffix} is {allowed[0]}); rename the output or drop --format")
    return fmt


def _say(msg: str) -> None:
    sys.stderr.write(f"swaylab simulate: {msg}\n")
    sys.stderr.flush()


_STAGES = 5
"""Progress stages: plan, joint states, IMU, ranges, write."""


def run(args: argparse.Namespace) -> int:
    """Execute ``swaylab simulate``; returns the exit code."""
    fmt = _format(args.format, Path(args.output))
    if args.gait not in GAITS:
        raise UsageError(f"unknown gait {args.gait!r}; use one of {', '.join(GAITS)}")
    if args.springs_model not in TIRE_MODELS:
        raise UsageError(f"unknown springs model {args.springs_model!r}; use one of "
                         f"{', '.join(TIRE_MODELS)}")
    if args.steps is not None and args.gait == "calibration":
        raise UsageError("--steps applies to walks; the calibration routine has fixed poses")
    if args.steps is not None and not 1 <= args.steps <= MAX_STEPS:
        raise UsageError(f"--steps must lie in 1..{MAX_STEPS} (the 5 m walk), got {args.steps}")
    if args.seed < 0:
        raise UsageError(f"--seed must be >= 0, got {args.seed}")
    if not 0.0 <= args.payload <= MAX_PAYLOAD_KG:
        raise UsageError(f"--payload {args.payload:g}: give the payload in kg, "
                         f"0..{MAX_PAYLOAD_KG:g}")
    if not (math.isfinite(args.spring_spread) and 0.0 <= args.spring_spread < 1.0):
        raise UsageError(f"--spring-spread {args.spring_spread:g}: a relative spread in [0, 1)")
    for flag, field, _text, _scale in _NOISE_FLAGS:
        value = getattr(args, field)
        if value is not None and not math.isfinite(value):
            raise UsageError(f"{flag} {value:g}: must be a finite number")

    import numpy as np

    from calibration.rig import load_rig
    from pipeline.cli.progress import Progress
    from pipeline.fileio.springs_file import read_springs_file
    from pipeline.simulate.output import check_outputs, write_simulation
    from pipeline.simulate.plans import build_plan
    from pipeline.simulate.run import simulate
    from pipeline.simulate.springs_truth import true_springs
    from pipeline.statics.springs import ATHLETE_PNEUMATIC_K_N_PER_M

    out = Path(args.output)
    inputs = [p for p in (args.springs, args.robot, args.rig) if p is not None]
    check_outputs(out, fmt, overwrite=args.overwrite, inputs=inputs)  # before the simulation
    cfg = _config(args)
    slope = None
    if args.slope_deg is not None:  # its numbers checked before any work or status line
        from pipeline.gait.slope import Slope

        slope = Slope.from_degrees(args.slope_deg, args.slope_heading_deg, args.chassis)
    robot = robot_from_args(args, payload_kg=args.payload)
    rig_file = args.rig if args.rig is not None else robot.default_rig_path
    corners = None if rig_file is None else load_rig(rig_file, robot).corners_base_m
    if args.springs is not None:
        springs = read_springs_file(args.springs, robot.n_legs, robot=robot).springs
    else:
        nominal = robot.default_k_zz_n_m or ATHLETE_PNEUMATIC_K_N_PER_M
        springs = true_springs(robot.n_legs, np.random.default_rng([args.seed, 0x5EED]),
                               model=args.springs_model, spread=args.spring_spread,
                               nominal_k_n_per_m=nominal)
    bar = Progress(_STAGES, "swaylab simulate", unit="stages")

    def stage(msg: str) -> None:
        _say(msg)
        bar.update(1)

    _say(f"planning the {args.gait} gait")
    plan = build_plan(robot, args.gait,
                      n_steps=DEFAULT_STEPS if args.steps is None else args.steps)
    if slope is not None:
        from pipeline.gait.slope import place_on_slope

        placed = place_on_slope(robot, plan, slope)
        if placed.unreachable.any():
            raise UsageError(f"on this {args.slope_deg:g} deg slope a leg cannot reach its "
                             "target at some waypoint (swaylab predict --slope-deg names "
                             "them): fewer --steps, a gentler slope or --chassis parallel")
        plan = placed.plan
    stage(f"simulating {len(plan.moves)} moves on {springs.model} springs "
          f"(k_zz {springs.k_zz_n_per_m.min():.0f}-{springs.k_zz_n_per_m.max():.0f} N/m)")
    sim = simulate(robot, plan, springs, cfg, progress=stage, corners_base_m=corners)
    log, npz, js = write_simulation(sim, out, fmt, overwrite=args.overwrite)
    bar.set(_STAGES)
    bar.close()  # on success only: an error stays the one line main() prints
    _say(f"wrote {log} ({fmt}), {npz.name}, {js.name}")
    return 0
