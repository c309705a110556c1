"""``swaylab calibrate LOG -o springs.toml``: tire spring constants fitted from a calibration run.

In: command-line arguments (the log, the rig file, mode, spring model, payload, report
directory). Out: the springs file (docs/formats.md) at ``-o``, optionally a ``--report``
directory of figures (SVG + PNG) with their data (CSV), and a summary of the fit on stdout.
The work is done by :mod:`calibration`; this module only parses, calls and prints.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from pipeline.cli.options import (
    MAPPING_EPILOG,
    add_mapping_arguments,
    add_payload_argument,
    add_robot_argument,
    mapping_from_args,
    robot_from_args,
)
from pipeline.cli.progress import Progress

EPILOG = """examples:
  swaylab calibrate cal.mcap -o springs.toml              laser mode if the log has lasers
  swaylab calibrate cal.mcap -o springs.toml --mode imu   body tilt from the IMU only
  swaylab calibrate cal.mcap -o springs.toml --rig rig.toml --report cal_report
  swaylab calibrate cal.mcap -o springs.toml --payload 200 --model two_stage
  swaylab calibrate quad_cal.mcap -o quad_springs.toml --robot quadruped.toml
  swaylab estimate walk.mcap --springs springs.toml ...  every stage reads the result

The holds (poses held still >= 1 s) are found in the data; the fit's sigmas, correlation,
rank and the constants the holds cannot separate are printed and written to the file's
[fit] table. Per-foot values that are not identified are refused unless
--allow-unidentified.
"""


def register(subparsers: Any) -> None:
    """Add the ``calibrate`` subcommand."""
    p = subparsers.add_parser(
        "calibrate", help="fit the tire spring constants to a calibration run",
        description="Find the still holds of a calibration run, average every sensor over "
                    "each, and fit per-foot tire stiffness of the spring-mass model by "
                    "weighted least squares against the laser corner heights / tire "
                    "compressions (laser mode) or the body tilt from the IMU (imu mode).",
        epilog=EPILOG + "\n" + MAPPING_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("log", type=Path, help="MCAP file, .bag file or ROS 2 bag directory")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="TOML",
                   help="springs file to write (TOML, docs/formats.md)")
    p.add_argument("--rig", type=Path, default=None, metavar="FILE",
                   help="rig TOML: [corners] corner_k = [x, y, z] in {R}, m, one per leg "
                        "(default: the robot file's [defaults] rig; ATHLETE: the simulator's "
                        "corners; another robot without one is calibrated in imu mode)")
    p.add_argument("--mode", default="auto", choices=("auto", "laser", "imu"),
                   help="auto (laser if the log has Range readings), laser or imu")
    p.add_argument("--model", default="auto", choices=("auto", "linear", "two_stage"),
                   help="vertical spring model (auto: two-stage only when the linear one "
                        "fails the residual test)")
    add_payload_argument(p, "payload carried during the run, kg (default 0)")
    p.add_argument("--report", type=Path, default=None, metavar="DIR",
                   help="also write figures (SVG, PNG) and their data (CSV) to DIR")
    p.add_argument("--allow-unidentified", action="store_true",
                   help="write per-foot values even where the holds cannot separate them")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an earlier springs file / report directory")
    add_robot_argument(p)
    add_mapping_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Execute ``swaylab calibrate``; returns the exit code."""
    from pipeline.fileio.outputs import OutputDir, check_output_file, install_signal_handlers
    from pipeline.fileio.springs_file import SPRINGS

    install_signal_handlers()
    robot = robot_from_args(args)  # a bad robot file: one line, before anything is written
    rig_path = args.rig if args.rig is not None else robot.default_rig_path
    inputs = [args.log, *([rig_path] if rig_path is not None else [])]
    check_output_file(args.output, kind="toml", what=SPRINGS, overwrite=args.overwrite,
                      inputs=inputs)  # before the fitting stack is imported
    if args.report is not None:
        OutputDir(args.report, command="calibrate", overwrite=args.overwrite,
                  inputs=inputs).check()
    from calibration import (
        UnidentifiedError,
        calibrate,
        load_rig,
        write_calibration_report,
        write_springs,
    )
    from calibration.errors import FitError
    from calibration.summary import summary_lines
    from pipeline.ingest import ingest

    rig = load_rig(rig_path, robot) if rig_path is not None else None
    mapping = mapping_from_args(args, robot)
    bar = Progress(0, f"calibrate {args.log.name}")
    with bar:  # closed (one final line) only on success: an error stays the one stderr line
        tel = ingest(args.log, mapping, joint_names=robot.joint_names,
                     progress=lambda done, total: bar.set(done, total))
        try:
            cal = calibrate(tel, robot, rig=rig, mode=args.mode, model=args.model,
                            payload_kg=args.payload, allow_unidentified=args.allow_unidentified)
        except UnidentifiedError as err:
            if args.report is not None and err.calibration is not None:
                write_calibration_report(err.calibration, args.report,
                                         overwrite=args.overwrite)
                print(f"wrote {args.report} (figures of the unidentified fit)")
            raise
    if not cal.converged:
        raise FitError(f"{args.log}: the spring fit did not converge; nothing written "
                       f"({'; '.join(cal.warnings[-1:])})")
    for line in summary_lines(cal):
        print(line)
    for role, topic in tel.metadata.resolved_topics.items():
        print(f"  note: {topic} read as the {role} topic (the default is absent from the log)")
    if args.report is not None:
        write_calibration_report(cal, args.report, overwrite=args.overwrite)
        print(f"wrote {args.report}")
    write_springs(cal, args.output, overwrite=args.overwrite,
                  allow_unidentified=args.allow_unidentified, robot=robot)
    print(f"wrote {args.output}")
    return 0
