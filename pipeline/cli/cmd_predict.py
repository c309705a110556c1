"""``swaylab predict -o DIR``: predicted torque cost of the reference and optimised gaits.

In: scenario options (distance, face or heading, step length, payload, mu_s, springs file,
DOF subset, approaches, granularity). Out: in DIR ``prediction.json`` (fields documented in
:mod:`pipeline.gait.output`), ``<approach>.csv`` per approach, and the figures
``ratio_per_move``, ``body_path`` and ``contour_step<N>`` as SVG and PNG; a summary table on
stdout and progress on stderr. All work is done by :func:`pipeline.gait.predict.predict`.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.cli.progress import Progress
from pipeline.errors import UsageError
from pipeline.gait.predict import APPROACHES, DEMO_PAYLOAD_KG, THESIS_PEAKS, Scenario, predict
from pipeline.robot.model import default_robot
from pipeline.statics.springs import Springs

EXAMPLES = f"""examples:
  swaylab predict -o out/predict                    the thesis scenario, all six approaches
  swaylab predict -o out/p --approaches reference,sway --dofs x,y
  swaylab predict -o out/p --distance 2 --face 2 --payload 100 --mu-s 0.6
  swaylab predict -o out/p --springs springs.json --granularity lift_drop

approaches: {", ".join(APPROACHES)}
springs file: JSON with k_xx, k_yy, k_zz in N/m (one number or one per leg), optionally
  k_zz2 and f_break_n (two-stage tires), at the top level or under "springs".
"""


def register(subparsers: Any) -> None:
    """Add the ``predict`` subcommand."""
    p = subparsers.add_parser(
        "predict", help="predicted torque cost of the reference and optimised gaits",
        description="Plan the reference reverse-wave gait and predict its joint-torque cost, "
        "and that of the sway, null-space LP and combined gaits (thesis ch. 3-6).",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("-o", "--output", required=True, type=Path, metavar="DIR",
                   help="output directory (created; existing files are replaced)")
    p.add_argument("--distance", type=float, default=5.0, metavar="M",
                   help="distance to walk, m (default 5)")
    p.add_argument("--face", type=int, default=1, help="walk out of face K (default 1)")
    p.add_argument("--heading", type=float, default=None, metavar="DEG",
                   help="heading in the body frame, deg (overrides --face)")
    p.add_argument("--step-length", type=float, default=None, metavar="M",
                   help="stride lambda, m (default 0.952: 5 m in 34 steps)")
    p.add_argument("--payload", type=float, default=DEMO_PAYLOAD_KG, metavar="KG",
                   help=f"mass at the chassis, kg (default {DEMO_PAYLOAD_KG:g}: the reference "
                        "gait then peaks near the thesis' 103 %%)")
    p.add_argument("--mu-s", type=float, default=1.0, help="static friction (default 1.0)")
    p.add_argument("--springs", type=Path, default=None, metavar="JSON",
                   help="tire springs (for tolerances and --force-model springs)")
    p.add_argument("--force-model", choices=("zero_interaction", "springs"),
                   default="zero_interaction",
                   help="forces of the reference and sway costs (default zero_interaction)")
    p.add_argument("--dofs", default="x,y,yaw",
                   help="body offset DOFs of the sway optimisation (default x,y,yaw)")
    p.add_argument("--approaches", default=",".join(APPROACHES),
                   help="comma-separated approaches (default: all six)")
    p.add_argument("--granularity", choices=("lift", "lift_drop"), default="lift",
                   help="optimise at the lift waypoint, or at lift and drop (§4.6)")
    p.add_argument("--contour-step", type=int, default=None, metavar="N",
                   help="step of the contour plot (default: the sway gait's critical step)")
    p.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    p.add_argument("--no-plots", action="store_true", help="write no figures")
    p.add_argument("--no-tolerances", action="store_true", help="skip the ch. 5 tolerances")
    p.set_defaults(func=run)


def load_springs(path: Path, n_legs: int) -> Springs:
    """Springs from a JSON file (see the epilog)."""
    try:
        doc = json.loads(path.read_text())
    except OSError as err:
        raise UsageError(f"--springs {path}: {err.strerror}") from err
    except json.JSONDecodeError as err:
        raise UsageError(f"--springs {path}: not JSON ({err})") from err
    if isinstance(doc, dict) and isinstance(doc.get("springs"), dict):
        doc = doc["springs"]
    if not isinstance(doc, dict) or not all(k in doc for k in ("k_xx", "k_yy", "k_zz")):
        raise UsageError(f"--springs {path}: needs k_xx, k_yy and k_zz (N/m)")
    return Springs.create(n_legs, np.asarray(doc["k_xx"], float), np.asarray(doc["k_yy"], float),
                          np.asarray(doc["k_zz"], float),
                          None if doc.get("k_zz2") is None else np.asarray(doc["k_zz2"], float),
                          None if doc.get("f_break_n") is None else np.asarray(doc["f_break_n"],
                                                                              float))


def _split(text: str) -> tuple[str, ...]:
    return tuple(s.strip() for s in text.split(",") if s.strip())


def run(args: argparse.Namespace) -> int:
    """Predict, write, summarise."""
    from pipeline.gait.contour import contour_grid
    from pipeline.gait.output import write_prediction
    from pipeline.gait.plots import fig_body_path, fig_contour, fig_ratio_per_move, save_figure
    from pipeline.gait.sway import step_problems

    if args.workers < 1:
        raise UsageError("--workers must be >= 1")
    robot = default_robot()
    springs = None if args.springs is None else load_springs(args.springs, robot.n_legs)
    scenario = Scenario(
        distance_m=args.distance, face=args.face,
        heading_rad=None if args.heading is None else math.radians(args.heading),
        step_length_m=args.step_length, payload_kg=args.payload, mu_s=args.mu_s,
        springs=springs, dofs=_split(args.dofs), approaches=_split(args.approaches),
        granularity=args.granularity, force_model=args.force_model, workers=args.workers,
        with_tolerances=not args.no_tolerances)
    bars: dict[str, Progress] = {}

    def progress(stage: str, done: int, total: int) -> None:
        if stage not in bars:
            bars[stage] = Progress(total, stage, unit="steps" if stage == "optimise"
                                   else "approaches")
        bars[stage].set(done, total)
        if done >= total:
            bars[stage].close()

    try:
        pred = predict(robot, scenario, progress)
    finally:
        for b in bars.values():
            b.abandon()
    paths = write_prediction(pred, args.output)
    if not args.no_plots:
        paths += save_figure(fig_ratio_per_move(pred), args.output / "ratio_per_move")
        paths += save_figure(fig_body_path(pred), args.output / "body_path")
        paths += _contour(pred, args, robot, contour_grid, fig_contour, save_figure,
                          step_problems)
    _summary(pred)
    sys.stderr.write(f"wrote {len(paths)} files to {args.output}\n")
    return 0


def _contour(pred: Any, args: argparse.Namespace, robot: Any, contour_grid: Any,
             fig_contour: Any, save_figure: Any, step_problems: Any) -> list[Path]:
    sc = pred.scenario
    if "x" not in sc.dofs or "y" not in sc.dofs:
        sys.stderr.write("no contour plot: the DOF subset lacks x or y\n")
        return []
    sway = pred.approaches.get("sway")
    optima = {o.step: o for o in sway.optima if o.waypoint == "lift"} if sway else {}
    step = args.contour_step
    if step is None:
        step = (max(optima.values(), key=lambda o: o.cost_opt).step if optima else
                int(pred.approaches["reference"].cost.peak_move.step)
                if "reference" in pred.approaches else 1)
    if not 1 <= step <= pred.reference.n_steps:
        raise UsageError(f"--contour-step must lie in 1..{pred.reference.n_steps}")
    payload_robot = robot.with_payload(sc.payload_kg)
    prob = step_problems(payload_robot, pred.reference, step, sc.dofs, "lift", sc.min_ssm_m)[0]
    opt = optima.get(step)
    theta = np.zeros(prob.n_dof) if opt is None else opt.offset[list(prob.dof_idx)]
    others = theta.copy()
    ix, iy = prob.dofs.index("x"), prob.dofs.index("y")
    others[ix] = others[iy] = 0.0
    grid = contour_grid(prob, 0.4, 25, others)
    title = f"step {step}, leg {prob.leg} lifted (hatched: infeasible)"
    fig = fig_contour(grid, step, prob.leg, (float(theta[ix]), float(theta[iy])), title)
    return save_figure(fig, args.output / f"contour_step{step}")


def _summary(pred: Any) -> None:
    print(f"{'approach':20s} {'peak %':>8s} {'thesis %':>9s} {'at':>6s} {'step':>5s} "
          f"{'critical joint':18s} {'mu needed':>9s}")
    for name, a in pred.approaches.items():
        pm = a.cost.peak_move
        print(f"{name:20s} {100 * a.peak:8.1f} {100 * THESIS_PEAKS[name]:9.0f} "
              f"{pm.label if pm else '-':>6s} {pm.step if pm else '-':>5} "
              f"{pm.critical_joint if pm else '-':18s} {a.mu_needed:9.3f}")
