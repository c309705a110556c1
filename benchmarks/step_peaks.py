"""Per-step predicted peaks of every approach, this tree beside a previous revision.

``bench_run.py --previous REV`` compares what ``results.json`` keeps per step (the reference
and sway gaits) and every approach's walk peak; this check compares every approach step by
step (issue 21: the results of a faster prediction must equal the previous ones within 0.1
torque-ratio point per step). For each tree a child process (``PYTHONPATH`` at that tree)
fits the springs to the sample calibration log, ingests and estimates the walk log, predicts
every approach over its footfalls (``predict_walk``, as ``swaylab run`` does) and writes, per
approach, the peak of every step (the largest max torque ratio over the step's moves; null
when every move of the step is infeasible) to JSON. The parent prints per approach the number
of steps, the largest |difference| in points, the mean and the largest signed difference
(this - REV: negative is a lower, better predicted torque) and the steps predicted by one tree
only.

    python benchmarks/step_peaks.py --previous REV              # the 60-minute walk
    python benchmarks/step_peaks.py --previous REV --quick      # the 10-minute walk
    python benchmarks/step_peaks.py --log LOG --previous REV

The long walks are ``bench_run.py``'s (built and cached on first use).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from previous import ROOT, previous_tree, tree_env

TOLERANCE_POINTS = 0.1
"""Issue 21's bound on a step's change, torque-ratio points."""


def child(log: Path, out: Path) -> None:
    """In the child: springs, estimate and prediction of ``log``; per-step peaks to ``out``."""
    from pipeline.batch.calibration import springs_from_calibration
    from pipeline.estimate.windowed import estimate_log
    from pipeline.gait.footfalls import predict_walk
    from pipeline.ingest import ingest
    from pipeline.job.footfalls import footfalls_from_estimate
    from pipeline.robot.model import default_robot

    robot = default_robot()
    springs = springs_from_calibration(ROOT / "sample_logs" / "calibration.mcap", robot)
    t0 = time.perf_counter()
    est = estimate_log(ingest(log, joint_names=robot.joint_names), robot, springs=springs)
    t1 = time.perf_counter()
    wp = predict_walk(robot, footfalls_from_estimate(est, walk="reference"), springs=springs)
    t2 = time.perf_counter()
    steps: dict[str, dict[int, float | None]] = {}
    for name, app in wp.prediction.approaches.items():
        per: dict[int, list[float]] = {}
        for m in app.cost.moves:
            per.setdefault(int(m.step), []).append(float(m.max_ratio))
        steps[name] = {s: (None if np.all(np.isnan(v)) else float(np.nanmax(v)))
                       for s, v in per.items()}
    out.write_text(json.dumps({"estimate_s": t1 - t0, "predict_s": t2 - t1, "steps": steps}))


def run_child(tree: Path, log: Path, out: Path) -> dict[str, Any]:
    """The child of :func:`child` with ``tree``'s code; its JSON document."""
    proc = subprocess.run([sys.executable, __file__, "--child", str(log), str(out)],
                          capture_output=True, text=True, env=tree_env(tree), cwd=tree)
    if proc.returncode or not out.exists():
        raise SystemExit(f"the prediction of {tree.name} failed: {proc.stderr.strip()[-800:]}")
    doc: dict[str, Any] = json.loads(out.read_text())
    return doc


def compare(old: dict[str, Any], new: dict[str, Any], rev: str) -> bool:
    """Print the per-approach differences; True when every step is within the tolerance."""
    ok = True
    print(f"  approach             steps  max|diff| pt  mean(this-{rev}) pt  max(this-{rev}) "
          "pt  one only")
    for name, cur in new["steps"].items():
        prev = old["steps"].get(name, {})
        both = [s for s in cur if s in prev and cur[s] is not None and prev[s] is not None]
        d = np.array([cur[s] - prev[s] for s in both]) * 100.0
        only = sum(1 for s in set(cur) | set(prev) if (cur.get(s) is None) != (prev.get(s) is None))
        worst = float(np.abs(d).max()) if d.size else 0.0
        ok &= worst <= TOLERANCE_POINTS and only == 0
        mean, top = (float(d.mean()), float(d.max())) if d.size else (0.0, 0.0)
        print(f"  {name:20s} {len(both):5d}  {worst:12.4f}  {mean:+17.4f}  {top:+16.4f}"
              f"  {only:8d}")
    return ok


def main() -> None:
    if len(sys.argv) == 4 and sys.argv[1] == "--child":
        child(Path(sys.argv[2]), Path(sys.argv[3]))
        return
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--previous", required=True, metavar="REV", help="the revision to compare")
    ap.add_argument("--quick", action="store_true", help="the 10-minute walk instead of 60")
    ap.add_argument("--log", type=Path, default=None, help="a walk log instead of a long walk")
    a = ap.parse_args()
    if a.log is not None:
        log = a.log
    else:
        from bench_run import make_long_walk

        log = make_long_walk(10.0 if a.quick else 60.0)
    with tempfile.TemporaryDirectory() as tmp, contextlib.ExitStack() as stack:
        prev = stack.enter_context(previous_tree(a.previous))
        old = run_child(prev, log, Path(tmp) / "old.json")
        new = run_child(ROOT, log, Path(tmp) / "new.json")
    print(f"{log.name}: predict_walk {old['predict_s']:.1f} s ({a.previous}) vs "
          f"{new['predict_s']:.1f} s (this tree), estimate {old['estimate_s']:.1f} vs "
          f"{new['estimate_s']:.1f} s")
    ok = compare(old, new, a.previous)
    print(f"every step within {TOLERANCE_POINTS} point: {'yes' if ok else 'NO'}")


if __name__ == "__main__":
    main()
