"""``swaylab run -o DIR``: the main job, field logs -> HTML and PDF report.

In: command-line arguments (logs, springs or calibration, rig, payload, the topic and
joint-name mapping every log is read with). Out: DIR with
``report.html``, ``report.pdf``, ``results.json``, the CSV tables, ``figures/`` and
``springs.toml`` (:mod:`reports.write`); a progress bar per stage on stderr, a one-line
summary per stage on stdout and, last, the verdict (:func:`pipeline.job.verdict.verdict_line`).
The work is :class:`pipeline.job.run.MainJob`; DIR is built in a
temporary directory and swapped in only when every file is written.
"""

from __future__ import annotations

import argparse
import sys
import time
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
  swaylab run -o swaylab-out                     the shipped sample logs (calibration,
                                                 reference walk, sway walk)
  swaylab run --calibration cal.mcap --reference ref.mcap --sway sway.mcap -o out
  swaylab run --springs springs.toml --reference ref.bag -o out --payload 120
  swaylab run -o out --overwrite                 replace an earlier swaylab run output
  swaylab run --reference long.mcap --springs s.toml --approaches reference,sway -o out
                                                 a long walk: skip the slow LP approaches
  swaylab run --robot quadruped -o qout          the shipped quadruped on its sample logs
  swaylab run --robot my_robot.toml --calibration cal.mcap --reference walk.mcap -o out
                                                 another robot: its joints, legs, default
                                                 springs and rig come from its robot file
  swaylab report out                             rebuild out/report.html and .pdf

Without log arguments the sample logs shipped with swaylab are used (found beside the
installed package, in the source tree pip installed from, or in $SWAYLAB_SAMPLE_LOGS): the
robot's own (ATHLETE's; sample_logs/quadruped/ for --robot quadruped).
Giving any log uses only the logs given. Exit 1 when a stage failed: the report is still
written, marked INCOMPLETE, and says what failed.
"""


def register(subparsers: Any) -> None:
    """Add the ``run`` subcommand."""
    p = subparsers.add_parser(
        "run", help="the main job: logs -> calibrated springs, estimates, predictions, report",
        description="Ingest the calibration run and the walks, fit the tire springs, estimate "
        "every joint's torque along each walk, predict the reference and sway gaits over the "
        "walks' own footfalls, and write an HTML and PDF report of measured vs predicted "
        "torque ratios.", epilog=EXAMPLES + "\n" + MAPPING_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("-o", "--output", required=True, type=Path, metavar="DIR",
                   help="output directory (refused if it exists, unless --overwrite and it "
                        "holds an earlier swaylab run)")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--calibration", type=Path, metavar="LOG", help="calibration run log")
    src.add_argument("--springs", type=Path, metavar="FILE",
                     help="springs file (TOML, as swaylab calibrate writes) instead of a "
                          "calibration run")
    p.add_argument("--reference", type=Path, metavar="LOG", help="log of the reference gait")
    p.add_argument("--sway", type=Path, metavar="LOG", help="log of the sway gait")
    p.add_argument("--rig", type=Path, metavar="FILE",
                   help="rig file: where the calibration lasers sit (default: the robot file's "
                        "[defaults] rig, else the simulator's)")
    add_payload_argument(p, "payload at the chassis centre of mass, kg (default 0)")
    add_window_argument(p)
    add_ground_argument(p)
    p.add_argument("--approaches", default=None, metavar="LIST",
                   help="comma-separated approaches to predict over each walk (default all "
                        "six: reference, sway, tangential_lp, full_lp, sway_tangential_lp, "
                        "sway_full_lp; reference and sway are always included). The sway + "
                        "LP approaches take about 90 %% of the prediction time")
    p.add_argument("--capacity", choices=("auto", "gaits", "all", "none"), default="auto",
                   help="payload capacity (the payload at which the peak reaches 100 %%): of "
                        "the reference and sway gaits, of all approaches (the sway + LP ones "
                        "re-optimise at several payloads: several times slower), none; auto "
                        "(default): the gaits' on walks of up to 50 steps, none on longer ones")
    p.add_argument("--overwrite", action="store_true",
                   help="replace DIR if it holds an earlier swaylab run output")
    add_robot_argument(p)
    add_mapping_arguments(p)
    p.set_defaults(func=run)


def _approaches(text: str | None) -> tuple[str, ...]:
    if text is None:  # every approach, without importing the planner (0.4 s) before a stage
        from pipeline.job.inputs import RunInputs

        return RunInputs.approaches
    from pipeline.gait.predict import APPROACHES

    names = [a.strip() for a in text.split(",") if a.strip()]
    bad = [a for a in names if a not in APPROACHES]
    if bad:
        raise UsageError(f"--approaches: unknown {', '.join(bad)}; choose from "
                         f"{', '.join(APPROACHES)}")
    return tuple(a for a in APPROACHES if a in {"reference", "sway", *names})


def _inputs(args: argparse.Namespace) -> Any:
    from pipeline.job.run import RunInputs
    from pipeline.job.samples import find_sample_logs

    given = [args.calibration, args.reference, args.sway]
    robot = robot_from_args(args)  # a bad robot file: one line, before any work
    mapping = mapping_from_args(args, robot)
    if all(g is None for g in given):
        logs = find_sample_logs(robot)  # the robot's own (ATHLETE's, the quadruped's)
        cal = None if args.springs is not None else logs.calibration
        return RunInputs(calibration=cal, springs=args.springs, reference=logs.reference,
                         sway=logs.sway, rig=args.rig, payload_kg=args.payload,
                         capacity=args.capacity, approaches=_approaches(args.approaches),
                         window_s=args.window_s, mapping=mapping, robot=robot,
                         ground=args.ground)
    if args.reference is None and args.sway is None:
        raise UsageError("give at least one walk: --reference LOG and/or --sway LOG")
    for flag, path in (("--calibration", args.calibration), ("--reference", args.reference),
                       ("--sway", args.sway), ("--springs", args.springs), ("--rig", args.rig)):
        if path is not None and not path.exists():
            raise UsageError(f"{flag} {path}: no such file or directory")
    return RunInputs(calibration=args.calibration, springs=args.springs,
                     reference=args.reference, sway=args.sway, rig=args.rig,
                     payload_kg=args.payload, capacity=args.capacity,
                     approaches=_approaches(args.approaches), window_s=args.window_s,
                     mapping=mapping, robot=robot, ground=args.ground)


def run(args: argparse.Namespace) -> int:
    """Check the output, run the stages, write the report, summarise."""
    from pipeline.cli.progress import Progress
    from pipeline.fileio.outputs import OutputDir, install_signal_handlers
    from pipeline.job.errors import IncompleteRunError
    from pipeline.job.run import MainJob, StageRecord
    from pipeline.job.verdict import verdict_line
    from reports.schema import WALK_ROLES
    from reports.write import write_report_dir

    inputs = _inputs(args)
    files = [p for p in (inputs.calibration, inputs.springs, inputs.reference, inputs.sway,
                         inputs.rig, args.robot) if p is not None]
    mapping_files = [*([args.mapping] if args.mapping else []),
                     *(inputs.mapping.msg_paths() if inputs.mapping else [])]
    out = OutputDir(args.output, command="run", overwrite=args.overwrite,
                    inputs=files + mapping_files,
                    settings={"payload_kg": inputs.payload_kg,
                              "logs": [str(p) for p in files]})
    out.check()  # refuse before any work
    bars: dict[str, Progress] = {}
    tty = sys.stderr.isatty()

    def progress(label: str, done: int, total: int) -> None:
        bar = bars.get(label)
        if bar is None:
            bar = bars[label] = Progress(total, label, unit="")
        bar.set(done, total)

    def on_stage(rec: StageRecord) -> None:
        for bar in bars.values():
            bar.abandon()
        bars.clear()
        mark = "ok" if rec.status == "ok" else rec.status.upper()
        if not tty:  # a pipe or a log file: one line per stage instead of the bars
            sys.stderr.write(f"swaylab run: {rec.stage} {rec.item}: {mark} in "
                             f"{rec.wall_s:.1f} s\n")
            sys.stderr.flush()
        line = f"{rec.stage:9s} {rec.item:28s} {mark:7s} {rec.wall_s:6.1f} s  {rec.summary}"
        if rec.error:
            line += f": {rec.error}"
        print(line, flush=True)

    try:
        outcome = MainJob(inputs, progress=progress, on_stage=on_stage).run()
    finally:
        for bar in bars.values():
            bar.abandon()
    install_signal_handlers()  # only now: the planner's forked workers must keep the default
    t0 = time.perf_counter()
    if not tty:
        sys.stderr.write("swaylab run: report: writing report.html, report.pdf, tables, "
                         "figures\n")
        sys.stderr.flush()
    with out:
        paths = write_report_dir(outcome.doc, out.path, outcome.springs_text)
    print(f"report    {'report.html, report.pdf':28s} ok      {time.perf_counter() - t0:6.1f} s  "
          f"{len(paths)} files in {args.output}")
    print(verdict_line(outcome.doc, WALK_ROLES), flush=True)
    failures = outcome.failures
    if failures:
        what = "; ".join(f"{f['stage']} {f['item']}" for f in failures)
        raise IncompleteRunError(f"{len(failures)} stage(s) failed ({what}); the report in "
                                 f"{args.output} is marked INCOMPLETE and says what failed")
    sys.stdout.flush()
    return 0
