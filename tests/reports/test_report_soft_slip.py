"""``swaylab run`` on a simulated walk over soft ground (``--soft-patch``: 60 % of the tire's
stiffness under the plants of legs 6 and 5) as the reference walk and a walk in which a loaded
foot slides 30 mm (``--slip``) as the sway walk, both with the true springs. The report must
flag the patch footfalls as soft, list the slip (time, leg, distance) with its figure, and
say "no slips" / "uniform ground" in one line where there are none. The slip walk's log name
carries markup: the report shows it as text."""

from __future__ import annotations

import contextlib
import html
import io
import json
import re
from pathlib import Path
from typing import Any

import pytest

from pipeline.cli.main import main
from pipeline.gait import plan_reference_gait
from pipeline.robot.model import default_robot
from pipeline.simulate import first_steps

SEED = "1"
SOFT_STEPS = 4
SLIP = (11.0, 2, 0.03, 0.0)
"""(t s since the start, leg, dx, dy m): leg 2 slides 30 mm while another foot swings."""
SLIP_LOG = "slip<b>.mcap"


def _plant_xy(leg: int) -> tuple[float, float]:
    """Where the plan sets ``leg`` down on its first step, {W} m (the test's patch centres)."""
    plan = first_steps(plan_reference_gait(default_robot()), SOFT_STEPS)
    m = next(m for m in plan.moves if m.kind == "plant" and m.leg == leg)
    return float(m.goal.contacts_world_m[leg - 1, 0]), float(m.goal.contacts_world_m[leg - 1, 1])


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    tmp = Path(tmp_path_factory.mktemp("softslip"))
    patches = [a for leg in (6, 5) for a in
               ("--soft-patch", ",".join(f"{v:.4f}" for v in (*_plant_xy(leg), 0.1, 0.6)))]
    assert main(["simulate", "-o", str(tmp / "soft.mcap"), "--steps", str(SOFT_STEPS),
                 "--seed", SEED, *patches]) == 0
    assert main(["simulate", "-o", str(tmp / SLIP_LOG), "--steps", "3", "--seed", SEED,
                 "--slip", ",".join(str(v) for v in SLIP)]) == 0
    out = tmp / "out"
    with contextlib.redirect_stdout(io.StringIO()):
        code = main(["run", "--springs", str(tmp / "soft.truth.json"), "--reference",
                     str(tmp / "soft.mcap"), "--sway", str(tmp / SLIP_LOG), "--approaches",
                     "reference", "--capacity", "none", "-o", str(out)])
    assert code == 0
    raw = (out / "report.html").read_text(encoding="utf-8")
    truth = {n: json.loads((tmp / f"{Path(n).stem}.truth.json").read_text(encoding="utf-8"))
             for n in ("soft.mcap", SLIP_LOG)}
    return {"doc": json.loads((out / "results.json").read_text(encoding="utf-8")), "raw": raw,
            "text": html.unescape(re.sub(r"<svg.*?</svg>", "", raw, flags=re.S)),
            "truth": truth, "out": out}


def _raw_section(text: str, walk: str, title: str) -> str:
    """The report's ``title`` subsection of the walk (HTML)."""
    part = text.split(f"{walk.capitalize()} walk:")[1].split(f"<h3>{title}</h3>")[1]
    return part.split("<h3>")[0].split("<h2")[0]


def _plain(part: str) -> str:
    return re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", part)).strip()


def _section(text: str, walk: str, title: str) -> str:
    """The report's ``title`` subsection of the walk, tags stripped."""
    return _plain(_raw_section(text, walk, title))


def _rows(text: str, walk: str, title: str) -> list[str]:
    """The table rows of the subsection, each as plain text."""
    return [_plain(r) for r in _raw_section(text, walk, title).split("<tr>")[1:]]


def test_every_patch_footfall_is_flagged_soft(run: dict[str, Any]) -> None:
    truth = run["truth"]["soft.mcap"]
    t0 = truth["t0_s"]
    on_patch = [f for f in truth["footfalls"] if f["factor"] < 1.0]
    assert sorted(f["leg"] for f in on_patch) == [5, 6]
    feet = run["doc"]["reference"]["footfalls"]
    springs = run["doc"]["springs"]["k_zz"]
    rows = _rows(run["text"], "reference", "Ground stiffness")
    for tf in on_patch:
        mid = [f for f in feet if f["leg"] == tf["leg"]
               and tf["t_down"] - t0 <= 0.5 * (f["t_down"] + f["t_up"]) <= tf["t_up"] - t0]
        assert len(mid) == 1 and mid[0]["ground"] == "soft"
        assert mid[0]["k_zz"] < springs[tf["leg"] - 1]  # softer than the tire alone
        start = f"{tf['leg']} {mid[0]['step']} {mid[0]['t_down']:.1f} "
        assert [r for r in rows if r.startswith(start) and r.endswith(" SOFT")], (start, rows)
    flagged = [f for f in feet if f["ground"] in ("soft", "hard")]
    assert len(flagged) == len(on_patch)  # and nothing else
    assert f"{len(flagged)} on soft or hard ground" in _section(run["text"], "reference",
                                                                "Ground stiffness")


def test_the_slip_is_listed_with_its_figure(run: dict[str, Any]) -> None:
    walk = run["doc"]["sway"]
    t_slip, leg, dx, _ = SLIP
    t_rel = t_slip - (walk["t0_s"] - run["truth"][SLIP_LOG]["t0_s"])  # the walk's clock
    assert len(walk["slips"]) == 1
    s = walk["slips"][0]
    assert s["leg"] == leg and abs(s["t_start"] - t_rel) < 0.3
    assert abs(s["distance_m"] - dx) < 0.005
    text = _section(run["text"], "sway", "Slips")
    assert "1 slip(s)" in text
    assert f"{leg} {s['t_start']:.1f}–{s['t_end']:.1f} {1000 * s['distance_m']:.1f}" in text
    assert "fig-slips_sway" in run["raw"] and (run["out"] / "figures/slips_sway.svg").exists()


def test_none_said_in_one_line(run: dict[str, Any]) -> None:
    assert run["doc"]["reference"]["slips"] == []
    assert _section(run["text"], "reference", "Slips").strip() == (
        "No slips: no loaded foot slid.")
    stiff = _section(run["text"], "sway", "Ground stiffness")
    assert "Uniform ground:" in stiff and "<table" not in stiff
    assert "fig-slips_reference" not in run["raw"]


def test_log_names_are_escaped(run: dict[str, Any]) -> None:
    assert "slip&lt;b&gt;.mcap" in run["raw"] and "slip<b>" not in run["raw"]
