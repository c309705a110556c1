"""What ``swaylab run`` is given and what it records (no I/O, no physics).

In: the command line's choices. Out: :class:`RunInputs` (the logs, springs file, rig, payload,
capacity, approaches, window and mapping), :class:`StageRecord` (one stage on one item) and
:class:`RunOutcome` (the results document and the springs text), with the words
:func:`unidentified_message` and :func:`schedule_summary` the stage lines use.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pipeline.ingest.mapping import TopicMapping

AUTO_CAPACITY_STEPS = 50
"""``capacity="auto"`` computes the gaits' payload capacity on walks up to this many steps."""

ProgressFn = Callable[[str, int, int], None]
"""``progress(label, done, total)``: the CLI draws one bar per label."""


@dataclass(frozen=True)
class RunInputs:
    """What ``swaylab run`` was given. ``calibration`` and ``springs`` exclude each other;
    with neither, the robot's default springs are used (its file's ``[defaults] k_zz``;
    ATHLETE's 4 kgf/mm)."""

    calibration: Path | None = None
    springs: Path | None = None
    reference: Path | None = None
    sway: Path | None = None
    rig: Path | None = None
    payload_kg: float = 0.0
    capacity: str = "auto"
    """Payload capacity: ``"gaits"`` of the reference and sway gaits (the two a robot walks;
    about 5 s per 8-step walk), ``"all"`` six approaches (several times the prediction),
    ``"none"``, or ``"auto"``: ``"gaits"`` on walks of at most :data:`AUTO_CAPACITY_STEPS`
    steps, ``"none"`` on longer ones (the search re-plans the whole walk 4-8 times)."""
    approaches: tuple[str, ...] = ("reference", "sway", "tangential_lp", "full_lp",
                                   "sway_tangential_lp", "sway_full_lp")
    """Every approach by default (``pipeline.gait.predict.APPROACHES``, in its order; a test
    holds the two equal: the command line does not import the planner to say "all")."""
    window_s: float = 300.0
    """The walks are estimated in windows of this many seconds
    (:func:`pipeline.estimate.estimate_log`, as every command)."""
    ground: str = "auto"
    """The estimate's ground model: ``flat``, ``slope`` or ``auto``
    (:mod:`pipeline.estimate.terrain`)."""
    mapping: TopicMapping | None = None
    """How every log names its topics and joints (``--mapping``, ``--joint-states``, ...);
    None: the default topics and the robot's own joint names."""
    robot: Any = None
    """The :class:`~pipeline.robot.model.Robot` every stage uses (``--robot FILE``); None:
    the shipped ATHLETE. Its file's ``[log_names]`` map the logs' joint names, its
    ``[defaults]`` give the springs and the rig when neither is given."""

    def logs(self) -> list[tuple[str, Path]]:
        """``(role, path)`` of every log given, calibration first."""
        return [(r, p) for r, p in (("calibration", self.calibration),
                                    ("reference", self.reference), ("sway", self.sway))
                if p is not None]


@dataclass
class StageRecord:
    """One stage on one item: status ok|failed|skipped, wall time (s), a one-line summary."""

    stage: str
    item: str
    status: str
    wall_s: float
    summary: str
    error: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """The stage table row of results.json."""
        return {"stage": self.stage, "item": self.item, "status": self.status,
                "wall_s": self.wall_s, "summary": self.summary}


@dataclass
class RunOutcome:
    """The results document, the springs file text (None without springs) and the stages."""

    doc: dict[str, Any]
    springs_text: str | None
    records: list[StageRecord] = field(default_factory=list)

    @property
    def failures(self) -> list[dict[str, Any]]:
        """The stages that failed (``doc['failures']``)."""
        return list(self.doc["failures"])


def unidentified_message(err: Any, log_name: str) -> str:
    """An :class:`~calibration.errors.UnidentifiedError` in words that fit ``swaylab run``
    and ``swaylab batch`` (which use identified springs only, and take no
    ``--allow-unidentified``)."""
    cal = getattr(err, "calibration", None)
    what = "; ".join(getattr(cal, "unidentified", None) or []) or "rank deficient"
    return (f"{log_name}: the holds cannot separate the spring constants ({what}); add "
            "asymmetric poses or single-foot lifts to the run, or fit them anyway with "
            f"`swaylab calibrate {log_name} -o springs.toml --allow-unidentified` and pass "
            "--springs springs.toml")


def schedule_summary(schedules: Any) -> str:
    """``"2 by the rule, 1 at the logged pose, 0 not predicted"`` of a walk's step schedules."""
    n = {k: sum(1 for s in schedules if s.schedule == k)
         for k in ("rule", "logged", "unreachable")}
    return (f"{n['rule']} by the rule, {n['logged']} at the logged pose, "
            f"{n['unreachable']} not predicted")
