"""What `swaylab run` imports before its first stage: not the stages' modules (each stage
imports its own, and is timed with them), not the planner to name every approach."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from pipeline.gait.predict import APPROACHES
from pipeline.job.inputs import RunInputs

ROOT = Path(__file__).resolve().parents[2]


def test_the_default_approaches_are_every_approach_of_the_planner() -> None:
    assert RunInputs.approaches == APPROACHES == RunInputs().approaches


def test_the_job_and_its_inputs_import_no_stage() -> None:
    code = ("import sys\n"
            "import pipeline.job.run\n"
            "from pipeline.cli.cmd_run import _approaches\n"
            "assert _approaches(None) == pipeline.job.run.RunInputs.approaches\n"
            "heavy = ('pipeline.estimate', 'pipeline.gait.predict', 'pipeline.job.results',\n"
            "         'scipy.stats', 'matplotlib', 'weasyprint')\n"
            "print(sorted(m for m in heavy if m in sys.modules))\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, cwd=ROOT, timeout=120, check=True).stdout
    assert out.strip() == "[]"
