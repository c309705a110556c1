"""``swaylab predict -o DIR``: predicted torque cost of the reference and optimised gaits.

In: scenario options (distance, face or heading, step length, payload, mu_s, springs file,
DOF subset, approaches, granularity). Out: in DIR ``prediction.json`` (fields documented in
:mod:`pipeline.gait.output`), ``<approach>.csv`` per approach, and the figures
``ratio_per_move``, ``body_path`` and ``contour_step<N>`` as SVG and PNG; a summary table on
stdout, warnings and progress on stderr. All work is done by :mod:`pipeline.gait`; DIR is built
in a temporary sibling and swapped in when complete (:class:`pipeline.fileio.outputs.OutputDir`).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from pipeline.cli.options import add_robot_argument, robot_from_args
from pipeline.errors import UsageError

APPROACH_NAMES = ("reference", "sway", "tangential_lp", "full_lp", "sway_tangential_lp",
                  "sway_full_lp")
DEFAULT_PAYLOAD_KG = 192.0
"""Mirrors :data:`pipeline.gait.predict.DEMO_PAYLOAD_KG` (kept light here for ``--help``;
tests check they agree)."""

EXAMPLES = f"""examples:
  swaylab predict -o out/predict                    the thesis scenario, all six approaches
  swaylab predict -o out/p --payload 0              the bare robot (the sample logs' case)
  swaylab predict -o out/p --approaches reference,sway --dofs x,y
  swaylab predict -o out/p --distance 2 --face 2 --payload 100 --mu-s 0.6
  swaylab predict -o out/p --springs springs.toml --granularity lift_drop
  swaylab predict -o out/p --distance 1 --capacity reference,sway --overwrite
  swaylab predict -o out/q --robot quadruped.toml --payload 0   another robot, from its [stand]
  swaylab predict -o out/s --slope-deg 7 --approaches reference,sway   uphill out face 1

payload: the default {DEFAULT_PAYLOAD_KG:g} kg is CALIBRATED: with it the reference gait of the
  thesis scenario peaks at the thesis' 103 % on the assumed ATHLETE geometry (81.5 % without
  payload, at step 4 rather than the thesis' step 5). The sample logs carry no payload: use
  --payload 0 to compare with them. The thesis column of the table is shown only for the
  thesis scenario (5 m out face 1, default stride and payload).
springs: the springs file of docs/formats.md (TOML, what `swaylab calibrate` writes; a
  JSON file with k_xx, k_yy, k_zz is accepted too). With springs every approach is costed
  at the pose after sag, the reference and sway costs with the spring-mass forces
  (--force-model overrides).
approaches: {", ".join(APPROACH_NAMES)}
"""


def register(subparsers: Any) -> None:
    """Add the ``predict`` subcommand."""
    p = subparsers.add_parser(
        "predict", help="predicted torque cost of the reference and optimised gaits",
        description="Plan the reference reverse-wave gait and predict its joint-torque cost, "
        "and that of the sway, null-space LP and combined gaits (thesis ch. 3-6).",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("-o", "--output", required=True, type=Path, metavar="DIR",
                   help="output directory (created; an earlier predict output is replaced "
                        "only with --overwrite)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace DIR if it holds an earlier swaylab predict output")
    p.add_argument("--distance", type=float, default=None, metavar="M",
                   help="distance to walk, m (default: 5 for ATHLETE; 5.25 strides for "
                        "another robot)")
    p.add_argument("--face", type=int, default=1, help="walk out of face K (default 1)")
    p.add_argument("--heading", type=float, default=None, metavar="DEG",
                   help="heading in the body frame, deg (overrides --face)")
    p.add_argument("--step-length", type=float, default=None, metavar="M",
                   help="stride lambda, m (default: ATHLETE 0.952, 5 m in 34 steps; "
                        "another robot half its leg length, README \"Any legged robot\")")
    p.add_argument("--payload", type=float, default=None, metavar="KG",
                   help=f"mass at the chassis, kg (default: ATHLETE {DEFAULT_PAYLOAD_KG:g}, "
                        "calibrated so the reference gait peaks at the thesis' 103 %%, see "
                        "below; another robot 0)")
    p.add_argument("--mu-s", type=float, default=1.0, help="static friction (default 1.0)")
    p.add_argument("--springs", type=Path, default=None, metavar="FILE",
                   help="tire springs file (TOML, or JSON alias): costs at the sagged pose")
    p.add_argument("--force-model", choices=("zero_interaction", "springs"), default=None,
                   help="forces of the reference and sway costs (default: springs if "
                        "--springs is given, else zero_interaction)")
    p.add_argument("--dofs", default="x,y,yaw",
                   help="body offset DOFs of the sway optimisation (default x,y,yaw)")
    p.add_argument("--approaches", default=",".join(APPROACH_NAMES),
                   help="comma-separated approaches (default: all six)")
    p.add_argument("--granularity", choices=("lift", "lift_drop"), default="lift",
                   help="optimise at the lift waypoint, or at lift and drop (§4.6)")
    p.add_argument("--contour-step", type=int, default=None, metavar="N",
                   help="step of the contour plot (default: the sway gait's critical step)")
    p.add_argument("--capacity", default=None, metavar="APPROACHES",
                   help="also find the payload capacity (peak = 100 %%) of these approaches "
                        "(comma-separated; re-plans several times, slow)")
    p.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    p.add_argument("--no-plots", action="store_true", help="write no figures")
    p.add_argument("--no-tolerances", action="store_true", help="skip the ch. 5 tolerances")
    p.add_argument("--slope-deg", type=float, default=None, metavar="A",
                   help="walk on a plane inclined A deg (0..45; README \"Slopes\")")
    p.add_argument("--slope-heading-deg", type=float, default=0.0, metavar="H",
                   help="uphill direction in {W}, deg from +x (default 0: out face 1)")
    p.add_argument("--chassis", choices=("level", "parallel"), default="level",
                   help="on a slope keep the chassis level (default, as ATHLETE) or parallel "
                        "to the ground")
    p.add_argument("--sag-compensation", action="store_true",
                   help="the sag-compensating gait: the planted legs hold the chassis where "
                        "the standing robot sagged to, level (brakes open, thesis §7.4), and "
                        "level it after each lifted foot has unloaded (a lift costs the worse "
                        "state); costs with the springs (--springs, else the default ones)")
    add_robot_argument(p)
    p.set_defaults(func=run)


def _split(text: str) -> tuple[str, ...]:
    return tuple(s.strip() for s in text.split(",") if s.strip())


def _check_args(args: argparse.Namespace) -> None:
    """Usage errors found before any work (and before any byte is written)."""
    if args.workers < 1:
        raise UsageError("--workers must be >= 1")
    if args.contour_step is not None and args.contour_step < 1:
        raise UsageError(f"--contour-step must be >= 1 (a step number), got {args.contour_step}")
    for name in ("distance", "payload", "mu_s", "step_length", "heading"):
        value = getattr(args, name)
        if value is not None and not math.isfinite(value):
            raise UsageError(f"--{name.replace('_', '-')} must be a finite number, got {value}")
    if args.capacity is not None:
        bad = [a for a in _split(args.capacity) if a not in _split(args.approaches)]
        if bad or not _split(args.capacity):
            raise UsageError(f"--capacity {args.capacity}: name approaches that are also in "
                             "--approaches")


def run(args: argparse.Namespace) -> int:
    """Validate, predict, write, summarise; exit 1 if an approach has no feasible move."""
    _check_args(args)
    from pipeline.fileio.outputs import OutputDir
    from pipeline.gait.contour import contour_figure_inputs
    from pipeline.gait.output import write_prediction
    from pipeline.gait.payload import payload_capacity
    from pipeline.gait.plots import fig_body_path, fig_contour, fig_ratio_per_move, save_figure
    from pipeline.gait.predict import Scenario, predict

    robot = robot_from_args(args)  # a bad robot file: one line, before anything is written
    springs = None
    if args.springs is not None:
        from pipeline.fileio.springs_file import read_springs_file

        sf = read_springs_file(args.springs, robot.n_legs, robot=robot)
        springs = sf.springs
        for note in sf.warnings:
            sys.stderr.write(f"WARNING: {note}\n")
    slope = None
    if args.slope_deg is not None:
        from pipeline.gait.slope import Slope

        slope = Slope.from_degrees(args.slope_deg, args.slope_heading_deg, args.chassis)
    scenario = Scenario(slope=slope, sag_compensation=args.sag_compensation,
        distance_m=args.distance, face=args.face,
        heading_rad=None if args.heading is None else math.radians(args.heading),
        step_length_m=args.step_length, mu_s=args.mu_s,
        payload_kg=args.payload if args.payload is not None
        else DEFAULT_PAYLOAD_KG if robot.is_default else 0.0,
        springs=springs, dofs=_split(args.dofs), approaches=_split(args.approaches),
        granularity=args.granularity, force_model=args.force_model, workers=args.workers,
        with_tolerances=not args.no_tolerances)
    scenario.check()
    out_dir = OutputDir(args.output, command="predict", overwrite=args.overwrite,
                        inputs=[] if args.springs is None else [args.springs])
    out_dir.check()
    pred = _with_progress(lambda progress: predict(robot, scenario, progress))
    if args.contour_step is not None and args.contour_step > pred.reference.n_steps:
        raise UsageError(f"--contour-step must lie in 1..{pred.reference.n_steps}")
    capacities = []
    for name in _split(args.capacity or ""):
        sys.stderr.write(f"payload capacity of {name} ...\n")
        capacities.append(payload_capacity(robot, scenario, name))
    with out_dir as out:
        paths = write_prediction(pred, out.path, capacities=capacities, robot=robot)
        if not args.no_plots:
            paths += save_figure(fig_ratio_per_move(pred), out.path / "ratio_per_move")
            paths += save_figure(fig_body_path(pred), out.path / "body_path")
            if "x" in scenario.dofs and "y" in scenario.dofs:
                c = contour_figure_inputs(robot, pred, args.contour_step)
                fig = fig_contour(c.grid, c.step, c.leg, c.optimum_xy, c.title, c.slice_yaw_rad)
                paths += save_figure(fig, out.path / f"contour_step{c.step}")
            else:
                sys.stderr.write("no contour plot: the DOF subset lacks x or y\n")
    _summary(pred, capacities)
    for line in pred.warnings:
        sys.stderr.write(f"WARNING: {line}\n")
    sys.stderr.write(f"wrote {len(paths)} files to {args.output}\n")
    hopeless = [n for n, a in pred.approaches.items() if all(m.infeasible for m in a.cost.moves)]
    if hopeless:
        sys.stderr.write(f"swaylab predict: error: {', '.join(hopeless)} infeasible on every "
                         "move (see the warnings); the prediction is incomplete\n")
        return 1
    return 0


def _with_progress(work: Any) -> Any:
    from pipeline.cli.progress import Progress

    bars: dict[str, Progress] = {}

    def progress(stage: str, done: int, total: int) -> None:
        if stage not in bars:
            bars[stage] = Progress(total, stage, unit="steps" if stage == "optimise"
                                   else "approaches")
        bars[stage].set(done, total)
        if done >= total:
            bars[stage].close()

    try:
        return work(progress)
    finally:
        for b in bars.values():
            b.abandon()


def _summary(pred: Any, capacities: list[Any]) -> None:
    from pipeline.gait.predict import DEMO_PAYLOAD_KG, PAYLOAD_NOTE, THESIS_PEAKS

    sc = pred.scenario
    thesis = pred.is_thesis_scenario
    print(f"payload {sc.payload_kg:g} kg"
          + (f" ({PAYLOAD_NOTE})" if sc.payload_kg == DEMO_PAYLOAD_KG else "")
          + f"; forces {sc.cost_force_model}"
          + ("; sag-compensating: chassis held where it stood, levelled after each "
             "lift's foot unloads (brakes open)"
             if sc.sag_compensation else
             "; costs at the pose after sag" if sc.springs is not None else ""))
    print(f"{'approach':20s} {'peak %':>8s}" + (f" {'thesis %':>9s}" if thesis else "")
          + f" {'at':>6s} {'step':>5s} {'critical joint':18s} {'mu needed':>9s}")
    for name, a in pred.approaches.items():
        pm = a.cost.peak_move
        peak = f"{100 * a.peak:8.1f}" if math.isfinite(a.peak) else f"{'infeas.':>8s}"
        print(f"{name:20s} {peak}" + (f" {100 * THESIS_PEAKS[name]:9.0f}" if thesis else "")
              + f" {pm.label if pm else '-':>6s} {pm.step if pm else '-':>5} "
              f"{pm.critical_joint if pm else '-':18s} {a.mu_needed:9.3f}")
    if pred.slope is not None:
        _slope_summary(pred.slope)
    for cap in capacities:
        state = "" if cap.converged else " (not converged: best payload below saturation)"
        print(f"payload capacity of {cap.approach}: {cap.payload_kg:.0f} kg "
              f"(peak {100 * cap.peak_at_capacity:.1f} %){state}")


def _slope_summary(doc: dict[str, Any]) -> None:
    """The slope lines of the summary (:mod:`pipeline.gait.slopereport`)."""
    sx, sy = doc["nesm_optimum_shift_m"]
    print(f"slope {doc['angle_deg']:g} deg, uphill {doc['heading_deg']:g} deg, "
          f"{doc['chassis']} chassis (lowered {doc['body_drop_m']:.3f} m); start NESM "
          f"{doc['nesm_start_m']:.3f} m, optimum shift [{sx:.3f}, {sy:.3f}] m "
          f"(NESM {doc['nesm_at_optimum_m']:.3f} m)")
    for name, block in doc["approaches"].items():
        for f in block["full_extension"]:
            labels = " ".join(f"{m['label']}@{m['step']}" for m in f["moves"][:8])
            more = f" (+{len(f['moves']) - 8})" if len(f["moves"]) > 8 else ""
            print(f"  {name}: leg {f['leg']} at full extension on {len(f['moves'])} moves: "
                  f"{labels}{more}")
