"""The main job: ingest -> calibrate -> estimate -> predict -> results document.

In: :class:`RunInputs` (the calibration log or a springs file, the reference and sway walk
logs, a rig file, a payload, the topic and joint-name mapping every log is read with) and a
robot. Out: :class:`RunOutcome` -- the results document
(:mod:`reports.schema`) and the springs file text; :mod:`reports.write` turns them into the
report directory. This module sits above the stages and calls each through its public API:
:func:`pipeline.ingest.ingest`, :func:`calibration.calibrate`,
:func:`pipeline.estimate.estimate_log` (the walks streamed and estimated window by window,
as every command estimates), :func:`pipeline.gait.footfalls.predict_walk`.

Prediction of a logged walk (issue item 2): the estimate's footfalls -- where each foot was at
the start, and per step the leg, its plant position and the body pose at lift -- drive the
planner, which costs its reference gait and every optimised gait over those same footfalls.
Each step's body follows the thesis' reference rule, or, where the rule cannot reach the
footfalls, the commanded pose the log shows; a step neither reaches is marked (with its
reason) and the others are still predicted: that is the walk's result, not a failed stage.
Nothing here reads a plan or a truth sidecar.

Failures: inputs that cannot form one run (logs of different robots) raise
:class:`~pipeline.job.errors.RunInputError` before anything is computed. A stage that fails on
one item is recorded (``failures``, the stage table, the walk's section) and the others go
on: a failed calibration falls back to the default springs (said in the springs section), a
failed walk leaves the other walk. The document then has ``complete = false``.
"""

from __future__ import annotations

__all__ = ["AUTO_CAPACITY_STEPS", "MainJob", "ProgressFn", "RunInputs", "RunOutcome",
           "StageRecord", "schedule_summary", "unidentified_message"]

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import SwaylabError
from pipeline.job.errors import RunInputError
from pipeline.job.inputs import (
    AUTO_CAPACITY_STEPS,
    ProgressFn,
    RunInputs,
    RunOutcome,
    StageRecord,
    schedule_summary,
    unidentified_message,
)


def _ground_words(est: Any) -> str:
    """``, ground slope 7.2 deg`` (the steepest walk's) or ``, ground flat``."""
    slopes = [g.terrain["slope_rad"] for g in est.segments
              if g.terrain and g.terrain.get("ground") == "slope"]
    return (f", ground slope {np.degrees(max(slopes)):.1f} deg" if slopes
            else ", ground flat" if any(g.terrain for g in est.segments) else "")


class MainJob:
    """Run the stages for ``inputs`` on ``robot`` (module docstring).

    ``on_stage(record)`` is called after each stage (the CLI prints the one-line summary);
    ``progress`` feeds the progress bars.
    """

    def __init__(self, inputs: RunInputs, robot: Any = None, *,
                 progress: ProgressFn | None = None,
                 on_stage: Callable[[StageRecord], None] | None = None) -> None:
        from pipeline.ingest.mapping import with_robot_log_names
        from pipeline.robot.model import default_robot

        if inputs.calibration is not None and inputs.springs is not None:
            raise RunInputError("give --calibration LOG or --springs FILE, not both")
        robot = robot if robot is not None else inputs.robot
        self.robot = robot if robot is not None else default_robot()
        self.mapping = with_robot_log_names(inputs.mapping, self.robot)
        """How every log is read: the given mapping over the robot file's ``[log_names]``."""
        self.inputs = inputs
        self.progress = progress
        self.on_stage = on_stage
        self.records: list[StageRecord] = []
        self.failures: list[dict[str, Any]] = []
        self.work: Path | None = None
        """While :meth:`run` runs: a temporary directory for the walks' streamed telemetry."""
        self.imu_mounting: Any = None
        """(3,) IMU mounting rotation vector from the springs file or the calibration."""

    # -- bookkeeping ---------------------------------------------------------------------
    def _record(self, stage: str, item: str, status: str, t0: float, summary: str,
                error: str | None = None) -> None:
        rec = StageRecord(stage, item, status, time.perf_counter() - t0, summary, error)
        self.records.append(rec)
        if status == "failed":
            self.failures.append({"stage": stage, "item": item, "error": error or summary})
        if self.on_stage is not None:
            self.on_stage(rec)

    def _bar(self, label: str) -> Callable[..., None] | None:
        prog = self.progress
        if prog is None:
            return None

        def cb(done: int, total: int, *rest: Any) -> None:
            prog(label, int(done), int(total))
        return cb

    def _stage_bar(self, label: str) -> ProgressFn | None:
        prog = self.progress
        if prog is None:
            return None

        def cb(stage: str, done: int, total: int) -> None:
            prog(f"{label}: {stage}", int(done), int(total))
        return cb

    # -- stages --------------------------------------------------------------------------
    def ingest_all(self) -> dict[str, Any]:
        """Ingest every log (the calibration run in memory, the walks streamed to Parquet in
        the work directory, in bounded memory, as ``swaylab estimate`` does); raise
        RunInputError when the logs are of different robots."""
        from pipeline.ingest.errors import MissingJointError

        tele: dict[str, Any] = {}
        wrong_robot: dict[str, str] = {}
        for role, path in self.inputs.logs():
            t0 = time.perf_counter()
            bar = self._bar(f"ingest {path.name}")
            try:
                from pipeline.estimate import open_log  # the stage's own imports, timed in it
                from pipeline.ingest import ingest

                if role == "calibration" or self.work is None:
                    tele[role] = ingest(path, self.mapping,
                                        joint_names=self.robot.joint_names, progress=bar)
                else:
                    (self.work / role).mkdir()
                    tele[role] = open_log(path, self.work / role, self.robot,
                                          self.mapping, progress=bar)
            except MissingJointError as err:
                wrong_robot[role] = str(err)
                continue
            except SwaylabError as err:
                self._record("ingest", path.name, "failed", t0, "unreadable", str(err))
                continue
            m = tele[role].metadata
            resolved = "".join(f"; {t} read as the {r} topic"
                               for r, t in m.resolved_topics.items())
            self._record("ingest", path.name, "ok", t0,
                         f"{len(tele[role])} samples, {m.duration_s:.1f} s, "
                         f"{len(m.warnings)} warning(s){resolved}")
        if wrong_robot:
            names = {r: p.name for r, p in self.inputs.logs()}
            bad = ", ".join(names[r] for r in wrong_robot)
            first = next(iter(wrong_robot.values()))
            if tele:
                raise RunInputError(
                    f"logs of different robots: {bad} lack joints of {self.robot.name} that "
                    f"{', '.join(names[r] for r in tele)} have ({first}); give logs of one "
                    "robot")
            raise RunInputError(f"no log is of robot {self.robot.name}: {first}")
        return tele

    def springs(self, tele: dict[str, Any]) -> tuple[Any, dict[str, Any], Any, str | None]:
        """Calibrate or read the springs: (Springs, springs section, calibration section or
        None, springs file text)."""
        t0 = time.perf_counter()
        from pipeline.fileio.springs_file import read_springs_file, springs_file_text
        from pipeline.job import results as build
        from pipeline.statics.springs import Springs, default_k_n_per_m, kgf_per_mm_text

        n = self.robot.n_legs
        if self.inputs.springs is not None:  # bad file, another leg count: the run cannot start
            sf = read_springs_file(self.inputs.springs, n, robot=self.robot)
            self.imu_mounting = sf.imu_mounting_rotvec_rad  # the [imu] table, if any
            sig = sf.sigma.get("k_zz")
            src = f"from the file {self.inputs.springs.name}"
            self._record("springs", self.inputs.springs.name, "ok", t0,
                         f"read, {sf.springs.model}"
                         + "".join(f"; warning: {w}" for w in sf.warnings))
            return (sf.springs, build.springs_section(sf.springs, mode="file", source=src,
                                                      k_zz_sigma=sig), None,
                    springs_file_text(sf.springs, sigma=sf.sigma, fit=sf.fit or None,
                                      comment=f"springs {src}",
                                      imu_mounting_rotvec_rad=sf.imu_mounting_rotvec_rad,
                                      robot=self.robot))
        cal_path = self.inputs.calibration
        if cal_path is not None and "calibration" in tele:
            try:
                from calibration import calibrate, load_rig
                from calibration.errors import UnidentifiedError

                rig_path = self.inputs.rig or self.robot.default_rig_path
                rig = None if rig_path is None else load_rig(rig_path, self.robot)
                cal = calibrate(tele["calibration"], self.robot, rig=rig,
                                payload_kg=self.inputs.payload_kg)
            except UnidentifiedError as err:
                self._record("calibrate", cal_path.name, "failed", t0, "no springs fitted",
                             unidentified_message(err, cal_path.name))
            except SwaylabError as err:
                self._record("calibrate", cal_path.name, "failed", t0, "no springs fitted",
                             str(err))
            else:
                sig = np.asarray(cal.k_zz_sigma_n_per_m, float)
                self._record("calibrate", cal_path.name, "ok", t0,
                             f"{cal.mode} mode, {cal.model}, k_zz "
                             f"{np.min(cal.springs.k_zz_n_per_m):.0f}-"
                             f"{np.max(cal.springs.k_zz_n_per_m):.0f} N/m, "
                             f"{'identifiable' if cal.identifiable else 'NOT identifiable'}")
                src = f"calibrated from {cal_path.name}"
                self.imu_mounting = cal.imu_mount_rad  # imu mode: the fitted mounting
                return (cal.springs, build.springs_section(cal.springs, mode=cal.mode,
                                                           source=src, k_zz_sigma=sig),
                        build.calibration_section(cal, cal_path.name),
                        springs_file_text(cal.springs, sigma={"k_zz": sig},
                                          fit={"mode": cal.mode, "log": cal_path.name},
                                          comment=f"springs {src} by swaylab run",
                                          imu_mounting_rotvec_rad=cal.imu_mount_rad,
                                          imu_mounting_sigma_rad=cal.imu_mount_sigma_rad,
                                          robot=self.robot))
        k = default_k_n_per_m(self.robot.default_k_zz_n_m)  # the robot file's [defaults] k_zz
        springs = Springs.create(n, k, k, k)
        why = ("the calibration failed" if cal_path is not None
               else "no calibration log or springs file was given")
        src = f"default {kgf_per_mm_text(k)} on every axis ({why})"
        return (springs, build.springs_section(springs, mode="default", source=src), None,
                springs_file_text(springs, comment=f"springs: {src}", robot=self.robot))

    def _estimate(self, path: Path, tele: Any, springs: Any, springs_source: str,
                  judge_sensors: bool) -> tuple[Any, str | None]:
        """(the walk's Estimate, None), or (None, why) when estimation fails (recorded)."""
        from pipeline.estimate import estimate_log

        t0 = time.perf_counter()
        try:
            est = estimate_log(tele, self.robot, springs=springs,
                               payload_kg=self.inputs.payload_kg,
                               progress=self._bar(f"estimate {path.name}"),
                               springs_source=springs_source, window_s=self.inputs.window_s,
                               judge_sensors=judge_sensors,
                               imu_mounting_rotvec_rad=self.imu_mounting,
                               ground=self.inputs.ground)
        except SwaylabError as err:
            self._record("estimate", path.name, "failed", t0, "no estimate", str(err))
            return None, str(err)
        self._record("estimate", path.name, "ok", t0,
                     f"{len(est.steps)} steps, {len(est.moves)} moves, peak "
                     f"{100 * np.nanmax(est.max_tau_ratio):.1f} % estimated, "
                     + (f"{len(est.flagged_sensors)} flagged sensor(s)" if est.sensors_judged
                        else "sensors not judged (default springs)") + _ground_words(est))
        return est, None

    def _predict_part(self, name: str, part: Any, springs: Any, n_steps: int,
                      schedules: list[Any]) -> dict[str, Any]:
        """One walk's prediction (``WalkPrediction.to_dict()``) over its footfalls, with the
        gaits' capacity when asked (``auto``: for a log of at most ``AUTO_CAPACITY_STEPS``
        steps, ``n_steps``); its step schedules are appended to ``schedules``."""
        from pipeline.gait.footfalls import predict_walk
        from pipeline.job.footfalls import footfalls_from_estimate

        feet = footfalls_from_estimate(part, walk=name)
        wp = predict_walk(self.robot, feet, approaches=self.inputs.approaches,
                          springs=springs,
                          payload_kg=self.inputs.payload_kg,
                          progress=self._stage_bar(f"predict {name}"),
                          with_capacity=self.inputs.capacity == "all")
        one = wp.to_dict()
        schedules += list(wp.step_schedules)
        gaits = tuple(a for a in ("reference", "sway") if a in self.inputs.approaches)
        mode = self.inputs.capacity
        if mode == "auto":
            mode = "gaits" if n_steps <= AUTO_CAPACITY_STEPS else "none"
        if mode == "gaits" and gaits:
            cap = predict_walk(self.robot, feet, approaches=gaits, springs=springs,
                               payload_kg=self.inputs.payload_kg,
                               with_tolerances=False, with_capacity=True).to_dict()
            for gait in gaits:
                one["approaches"][gait]["capacity"] = cap["approaches"][gait][
                    "capacity"]
        return one

    def _record_prediction(self, path: Path, est: Any, pred: dict[str, Any] | None,
                           schedules: list[Any], n_walks: int, t0: float) -> None:
        """The prediction stage's record: approaches, footfalls, schedules, the best peak."""
        from pipeline.estimate.segments import describe
        from pipeline.job import results as build

        if pred is None or not pred.get("approaches"):
            return
        apps = build.approach_rows(pred)
        best = min((a for a in apps if a["peak"] is not None), key=lambda a: a["peak"],
                   default=None)
        self._record("predict", path.name, "ok", t0,
                     f"{len(apps)} approaches over {len(est.steps)} footfalls ("
                     f"{schedule_summary(schedules)})"
                     + ("" if best is None else f", best {best['name']} "
                        f"{100 * best['peak']:.1f} %")
                     + ("" if n_walks == 1 else f"; {describe(est.segments)}"))

    def walk(self, role: str, path: Path, tele: Any, springs: Any,
             springs_source: str, judge_sensors: bool = True) -> dict[str, Any]:
        """Estimate one walk and predict the planner's gaits over its footfalls
        (``judge_sensors`` False on the default springs: the sensors are not judged)."""
        from pipeline.job import results as build

        est, est_error = self._estimate(path, tele, springs, springs_source, judge_sensors)
        if est is None:
            return build.failed_walk(path.name, f"estimate failed: {est_error}")
        t0 = time.perf_counter()
        from pipeline.gait.errors import NoPredictableStepError
        from pipeline.job.segments import joined_prediction, walk_parts

        error = None
        parts: list[tuple[int, dict[str, Any]]] = []
        status: dict[int, tuple[str, str | None]] = {}
        schedules: list[Any] = []
        walks = walk_parts(est)  # a log of several walks: each predicted on its own
        for k, (offset, part, note) in enumerate(walks):
            name = path.name if len(walks) == 1 else f"{path.name} (walk {k + 1})"
            if not part.steps:  # said in the results: "no step: ... a stance only"
                status[k] = ("no step", "this walk holds a stance only")
                continue
            try:
                one = self._predict_part(name, part, springs, len(est.steps), schedules)
                parts.append((offset, one))
                status[k] = ("ok", note)
            except NoPredictableStepError as err:  # the walk's result, said step by step
                parts.append((offset, {"approaches": {}, "warnings": [],
                                       "step_schedules": [sc.to_dict()
                                                          for sc in err.schedules]}))
                schedules += list(err.schedules)
                status[k] = ("ok", f"no step of {len(err.schedules)} can be predicted: no "
                             "body pose reaches their footfalls (reasons per step)")
                self._record("predict", name, "ok", t0,
                             f"no step of {len(err.schedules)} can be predicted: no body pose "
                             "reaches their footfalls (reasons per step in the report)")
            except SwaylabError as err:
                status[k] = ("failed", str(err))
                error = f"prediction failed: {err}" if len(walks) == 1 else (
                    f"prediction of walk {k + 1} failed: {err}")
                self._record("predict", name, "failed", t0, "no prediction", str(err))
        pred = joined_prediction(parts)
        self._record_prediction(path, est, pred, schedules, len(walks), t0)
        return build.walk_section(path.name, est, pred, error, status)

    def run(self) -> RunOutcome:
        """Every stage in order; the results document and the springs file text."""
        import shutil
        import tempfile

        self.work = Path(tempfile.mkdtemp(prefix="swaylab-run-"))
        try:
            return self._stages()
        finally:
            shutil.rmtree(self.work, ignore_errors=True)
            self.work = None

    def _stages(self) -> RunOutcome:
        tele = self.ingest_all()
        springs, springs_doc, cal_doc, springs_text = self.springs(tele)
        from pipeline.job import results as build  # imported by the springs stage
        from pipeline.robot.identity import robot_identity
        walks: dict[str, dict[str, Any] | None] = {}
        for role, path in ((r, p) for r, p in self.inputs.logs() if r != "calibration"):
            if role not in tele:
                walks[role] = build.failed_walk(path.name, "ingest failed: "
                                                + self._error_of("ingest", path.name))
                continue
            walks[role] = self.walk(role, path, tele[role], springs, springs_doc["source"],
                                    judge_sensors=springs_doc["mode"] != "default")
        logs = [build.log_section(r, p, tele[r].metadata) for r, p in self.inputs.logs()
                if r in tele]
        for log, (_r, p) in zip(logs, [rp for rp in self.inputs.logs() if rp[0] in tele],
                                strict=True):
            log["warnings"] = [w.replace(str(p), p.name) for w in log["warnings"]]
        logs += [{"role": r, "name": p.name, "format": None, "duration_s": None,
                  "n_samples": 0, "rates_hz": {}, "warnings": []}
                 for r, p in self.inputs.logs() if r not in tele]
        sp_in: dict[str, str | None]
        if self.inputs.springs is not None:
            sp_in = {"kind": "file", "name": self.inputs.springs.name}
        elif self.inputs.calibration is not None:
            sp_in = {"kind": "calibration", "name": self.inputs.calibration.name}
        else:
            sp_in = {"kind": "default", "name": None}
        rig = self.inputs.rig or (self.robot.default_rig_path
                                  if self.inputs.calibration is not None else None)
        doc = build.assemble(
            robot=build.robot_section(self.robot), identity=robot_identity(self.robot),
            payload_kg=self.inputs.payload_kg,
            logs=logs, springs_input=sp_in,
            rig=None if rig is None else rig.name,
            stages=[r.to_dict() for r in self.records], failures=self.failures,
            springs=springs_doc, calibration=cal_doc, walks=walks)
        return RunOutcome(doc=doc, springs_text=springs_text, records=list(self.records))

    def _error_of(self, stage: str, item: str) -> str:
        for f in self.failures:
            if f["stage"] == stage and f["item"] == item:
                return str(f["error"])
        return "unknown error"
