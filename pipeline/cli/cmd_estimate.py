"""``swaylab estimate LOG -o DIR``: a field log -> pose, forces, torques, moves, sensor biases.

In: command-line arguments (the log, the springs file, the payload, the topic mapping).
Out: ``DIR/estimate.npz``, ``estimate.parquet``, ``moves.csv``, ``estimate.json``
(:mod:`pipeline.estimate.files`), a summary on stdout and a progress bar on stderr.
The work is :func:`pipeline.estimate.windowed.estimate_log` (streaming ingest, then
:func:`pipeline.estimate.estimate` window by window in bounded memory); this module only
parses, calls and prints.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from pipeline.cli.options import (
    MAPPING_EPILOG,
    add_ground_argument,
    add_mapping_arguments,
    add_payload_argument,
    add_robot_argument,
    add_window_argument,
    mapping_from_args,
    robot_from_args,
)
from pipeline.errors import UsageError

EXAMPLES = """examples:
  swaylab estimate walk.mcap -o out/walk
  swaylab estimate walk.mcap -o out/walk --springs springs.toml --payload 300
  swaylab estimate walk.bag -o out/walk --payload 150 --payload-xyz 0.2,0,-0.1 --overwrite
  swaylab estimate walk_bag/ -o out/walk --imu ''        kinematics only (no IMU topic)
  swaylab estimate walk.mcap -o out/walk --imu-mounting-deg 2,0,0   IMU mounted 2 deg rolled
  swaylab estimate quad_walk.mcap -o out/q --robot quadruped.toml   another robot's log
  swaylab estimate slope.mcap -o out/s --springs springs.toml --ground slope   a slope walk
"""


def register(subparsers: Any) -> None:
    """Add the ``estimate`` subcommand."""
    parser = subparsers.add_parser(
        "estimate", help="reconstruct pose, contact forces, joint torques and moves from a log",
        description="Reconstruct, from a field log and never from a plan, the body pose, the "
                    "loaded feet, the spring-mass and zero-interaction contact forces, the "
                    "joint torques and torque ratios at every sample, the moves and steps, "
                    "and the torque sensors' biases (thesis ch. 7).",
        epilog=EXAMPLES + "\n" + MAPPING_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("log", type=Path, help="MCAP file, .bag file or ROS 2 bag directory")
    parser.add_argument("-o", "--output", type=Path, required=True, metavar="DIR",
                        help="output directory (estimate.npz, .parquet, moves.csv, .json)")
    parser.add_argument("--springs", type=Path, metavar="FILE",
                        help="springs file (TOML, docs/formats.md); default: the robot file's "
                             "[defaults] k_zz on every foot (ATHLETE: 4 kgf/mm)")
    add_payload_argument(parser, "payload mass at the chassis centre of mass, kg (default 0)")
    parser.add_argument("--payload-xyz", metavar="X,Y,Z",
                        help="payload centre of mass in {R}, m (default: the chassis CoM)")
    parser.add_argument("--imu-mounting-deg", metavar="R,P,Y",
                        help="the IMU's mounting in {R}, deg (extrinsic x-y-z; default: the "
                             "springs file's [imu] table, else measured from the log)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an earlier swaylab estimate output in DIR")
    add_ground_argument(parser)
    add_window_argument(parser)
    add_robot_argument(parser)
    add_mapping_arguments(parser)
    parser.set_defaults(func=run)


def parse_xyz(text: str | None, flag: str = "--payload-xyz", what: str = "X,Y,Z in m",
              example: str = "0.2,0,-0.1") -> tuple[float, float, float] | None:
    """``X,Y,Z`` -> three finite floats (UsageError otherwise); None stays None."""
    if text is None:
        return None
    parts = text.split(",")
    try:
        x, y, z = (float(p) for p in parts)
    except ValueError as err:
        raise UsageError(f"{flag} {text!r}: expected three numbers {what}, "
                         f"e.g. {example}") from err
    if not all(math.isfinite(v) for v in (x, y, z)):
        raise UsageError(f"{flag} {text!r}: the numbers must be finite")
    return x, y, z


def run(args: argparse.Namespace) -> int:
    """Ingest, estimate, write, print; 0 on success."""
    xyz = parse_xyz(args.payload_xyz)
    robot = robot_from_args(args)  # a bad robot file: one line, before anything is written
    mapping = mapping_from_args(args, robot)
    import numpy as np

    from pipeline.cli.progress import Progress
    from pipeline.estimate.windowed import discard_work, estimate_log
    from pipeline.fileio.outputs import OutputDir
    from pipeline.fileio.springs_file import read_springs_file

    out = OutputDir(args.output, command="estimate", overwrite=args.overwrite,
                    inputs=[args.log], settings={"springs": str(args.springs),
                                                 "payload_kg": args.payload,
                                                 "ground": args.ground})
    out.check()  # refuse a bad target before any work
    springs = None
    mount = None
    notes: tuple[str, ...] = ()
    if args.springs is not None:
        sf = read_springs_file(args.springs, robot.n_legs, robot=robot)
        springs, mount, notes = sf.springs, sf.imu_mounting_rotvec_rad, sf.warnings
    if args.imu_mounting_deg is not None:
        from scipy.spatial.transform import Rotation

        rpy = parse_xyz(args.imu_mounting_deg, "--imu-mounting-deg", "degrees R,P,Y", "2,0,0")
        mount = Rotation.from_euler("xyz", rpy, degrees=True).as_rotvec()
    with out, Progress(0, f"ingest {args.log.name}") as ing, \
            Progress(0, "estimate", unit="samples") as bar:
        est = estimate_log(args.log, robot, out_dir=out.path, mapping=mapping, springs=springs,
                           springs_source=None if args.springs is None else str(args.springs),
                           payload_kg=args.payload,
                           payload_xyz_m=None if xyz is None else np.array(xyz),
                           window_s=args.window_s, imu_mounting_rotvec_rad=mount,
                           ground=args.ground,
                           progress=lambda done, total: bar.set(done, total),
                           ingest_progress=lambda done, total: ing.set(done, total))
        lines = _summary(est, np)
        discard_work(out.path)
    print("\n".join(lines + [f"  warning: {w}" for w in notes]))
    for name in ("estimate.npz", "estimate.parquet", "moves.csv", "footfalls.csv", "slips.csv",
                 "estimate.json"):
        print(f"wrote {args.output / name}")
    return 0


def _summary(est: Any, np: Any) -> list[str]:
    """The stdout lines about ``est``."""
    n = len(est)
    valid = np.asarray(est.valid)
    peak = float(np.nanmax(est.max_tau_ratio)) if valid.any() else float("nan")
    peak_m = float(np.nanmax(est.max_tau_ratio_measured)) if valid.any() else float("nan")
    lifts = sum(1 for m in est.moves if m.kind == "lift")
    lines = [f"{est.ingest.get('source')}: {n} samples, {est.t[-1] - est.t[0]:.2f} s; "
             f"{int(valid.sum())} valid; springs: {est.springs_source}; payload "
             f"{est.payload_kg:g} kg; attitude: {est.attitude_source}; robot "
             f"{est.robot.get('name', '?')}",
             f"moves: {len(est.moves)} ({lifts} steps); peak torque ratio {100 * peak:.1f} % "
             f"modelled, {100 * peak_m:.1f} % measured"
             + ("" if est.sensors_judged else " (biases fitted on the default springs)")]
    lines += [f"  flagged sensor: {f['joint']} ({f['reason']})" for f in est.flagged_sensors]
    kinds = [f.ground for f in est.footfalls]
    learned = len(kinds) - kinds.count("unknown")
    lines.append(
        f"ground stiffness: {learned} of {len(kinds)} footfalls learned, "
        f"{kinds.count('soft')} soft, {kinds.count('hard')} hard; slips: {len(est.slips)}"
        if learned else "ground stiffness: not learned (the walk is too short to learn it "
        f"from); slips: {len(est.slips)}")
    lines += [_terrain_line(g) for g in est.segments if g.terrain]
    if not est.sensors_judged:
        lines.append("  torque sensors: not judged (default springs; pass --springs FILE)")
    lines += [f"  warning: {w}" for w in est.warnings]
    return lines


def _terrain_line(seg: Any) -> str:
    """One walk's ground: ``walk 1: ground slope 7.2 deg, uphill 0 deg ({W}); ...``."""
    ter = seg.terrain
    if ter["ground"] == "slope":
        what = (f"slope {math.degrees(ter['slope_rad']):.1f} deg, uphill "
                f"{math.degrees(ter['uphill_heading_rad']):.0f} deg from +x of {{W}}")
    else:
        what = "flat"
    return f"walk {seg.index + 1}: ground {what} ({ter['reason']})"

