"""The ingest entry point: any supported log -> one time-aligned :class:`Telemetry`.

In: a log path (MCAP file, ROS 1 bag, ROS 2 bag directory), a :class:`TopicMapping`, the
robot's joint order. Out: :class:`Telemetry` with :class:`IngestMetadata` saying what was
repaired, dropped, lost or salvaged. Raises a typed :class:`IngestError` for anything that
cannot be repaired (no joint topic, a joint never logged, positions in degrees, ...).
"""

from __future__ import annotations

import re
from collections.abc import Collection, Sequence
from pathlib import Path

import numpy as np

from pipeline.ingest import align
from pipeline.ingest.collect import Collected, RangeRaw, collect
from pipeline.ingest.errors import (
    EmptyLogError,
    IngestError,
    MissingJointError,
    PositionUnitsError,
    UnreadableLogError,
    brief,
    read_errors,
)
from pipeline.ingest.formats import detect
from pipeline.ingest.mapping import TopicMapping
from pipeline.ingest.readers import open_source
from pipeline.ingest.readers.base import ProgressFn
from pipeline.ingest.telemetry import Gap, IngestMetadata, RangeSeries, Telemetry
from pipeline.robot.names import default_joint_names

DEGREES_LIMIT_RAD = 2 * np.pi + 0.01
"""|q| above one turn cannot be a revolute ATHLETE joint in radians: it looks like degrees."""


def ingest(path: str | Path, mapping: TopicMapping | None = None, *,
           joint_names: Sequence[str] | None = None, progress: ProgressFn | None = None,
           fast: bool = True) -> Telemetry:
    """Read the log at ``path`` into a :class:`Telemetry` on the joint-state clock.

    Args:
        path: MCAP file, ROS 1 bag, or ROS 2 bag directory (format detected from content).
        mapping: topic roles and extra .msg files; default: the topics of docs/formats.md.
        joint_names: robot joint order (``Robot.joint_names``: their count and order come from
            the robot); default ``pipeline.robot.names.default_joint_names()`` (ATHLETE's).
            The log's names are read through ``mapping``'s joint renames (a robot file's
            ``[log_names]``: :func:`pipeline.ingest.mapping.with_robot_log_names`).
        progress: called as ``progress(done, total)`` in messages while reading.
        fast: use the vectorised JointState/Imu decoder (False: rosbags for every message).

    Raises:
        IngestError subclasses, each naming the file, the topic and what to do.
    """
    p = Path(path)
    mapping = mapping or TopicMapping()
    names = tuple(joint_names) if joint_names is not None else default_joint_names()
    log = detect(p)
    warnings: list[str] = []
    try:
        source = open_source(log)
        infos = {t.topic: t for t in source.topics()}
        data = collect(source, infos, mapping, names, p, warnings, progress, fast=fast)
    except IngestError:
        raise
    except read_errors() as err:  # damage the readers did not anticipate: still one clear line
        raise unreadable(p, log.fmt, err) from err
    meta = IngestMetadata(source=str(p), format=source.fmt, topics=data.mapping.topics(),
                          joint_names=names, fast_decoded=data.fast, dropped=dict(data.dropped))
    describe_mapping(meta, mapping, data.mapping, names)
    meta.lost = list(source.report.lost)
    meta.salvaged = list(source.report.salvaged)
    warnings[:0] = source.report.warnings
    tel = _assemble(p, data.mapping, names, data, meta, warnings)
    meta.warnings = warnings
    return tel


def describe_mapping(meta: IngestMetadata, asked: TopicMapping, used: TopicMapping,
                     names: Sequence[str]) -> None:
    """Record in ``meta`` the roles resolved to another topic than ``asked`` and the joints
    read under another name than the robot's."""
    meta.resolved_topics = {r: t for r, t in used.topics().items()
                            if t != asked.topics().get(r)}
    meta.joint_log_names = {n: ln for n, ln in zip(names, used.log_joint_names(names),
                                                   strict=True) if n != ln}


def unreadable(p: Path, fmt: str, err: BaseException) -> UnreadableLogError:
    """The one-line error for damage the readers did not anticipate (one of :func:`read_errors`)."""
    return UnreadableLogError(
        f"{p}: the {fmt} log could not be read ({brief(err)}); it is "
        "damaged in a way that cannot be salvaged: see `swaylab inspect`", path=p)


def degrees_error(p: Path, js_topic: str, deg: list[tuple[str, float]]) -> PositionUnitsError:
    """The error for joints whose |q| (``deg``: (name, max |q|) pairs) exceeds one turn."""
    listed = ", ".join(f"{n} (|q| up to {v:.1f})" for n, v in deg[:4])
    return PositionUnitsError(
        f"{p}: topic {js_topic}: joint positions look like degrees, not radians: {listed}"
        f"{'...' if len(deg) > 4 else ''}; convert the log to radians (JointState "
        "positions are rad)", path=p, topic=js_topic)


JOINT_NAMES_HINT = ("map the log's names to the robot's with [log_names] in the robot file, "
                    "--joint-names LOG_NAME=ROBOT_JOINT,... or a [joint_names] table in a "
                    "--mapping file")
"""What to do about a robot joint the log does not name: every log-reading command takes
these options (:mod:`pipeline.cli.options`)."""


def missing_joint_error(p: Path, js_topic: str, never: list[str], absent: bool,
                        log_names: dict[str, str] | None = None,
                        others: Collection[str] = (), *, n_joints: int | None = None,
                        robot_source: str = "the robot") -> MissingJointError:
    """The error for robot joints without any finite position (``absent``: never named at
    all); ``log_names``: robot joint -> the name it was looked up under, where renamed;
    ``others``: the names the log has that are no robot joint's; ``n_joints``: the robot's
    joint count (when ``never`` holds them all and the log names others, the log is of
    another robot or names its joints otherwise: said so); ``robot_source`` names the robot
    file."""
    what = "is never in" if absent else "has no finite position in"
    renamed = log_names or {}
    shown = [f"{n} (as {renamed[n]})" if n in renamed else n for n in never]
    theirs = sorted(others)
    if absent and theirs and n_joints is not None and len(never) == n_joints:
        return MissingJointError(
            f"{p}: topic {js_topic}: none of the log's {len(theirs)} joint names is a joint "
            f"of {robot_source} (the log names {', '.join(theirs[:4])}"
            f"{', ...' if len(theirs) > 4 else ''}; the robot's are {', '.join(shown[:3])}, "
            f"...); a log of another robot? Give its robot file with --robot, or "
            f"{JOINT_NAMES_HINT}", path=p, topic=js_topic)
    has = (f"; the log names {len(theirs)} other joint(s): {', '.join(theirs[:6])}"
           f"{'...' if len(theirs) > 6 else ''}" if theirs else "")
    of = f" of the {n_joints}" if n_joints is not None else ""
    return MissingJointError(
        f"{p}: joint {shown[0]} {what} topic {js_topic} ({len(never)}{of} joint(s) of "
        f"{robot_source} missing: {', '.join(shown[:6])}{'...' if len(never) > 6 else ''})"
        f"{has}; {JOINT_NAMES_HINT}", path=p, topic=js_topic)


def stamp_report(meta: IngestMetadata, topic: str, rep: align.StampReport, count: int,
                  warnings: list[str], path: Path) -> None:
    meta.message_counts[topic] = count
    meta.rates_hz[topic] = rep.rate_hz
    meta.gaps += [Gap(topic, a, b) for a, b in rep.gaps]
    for name, value in (("out_of_order", rep.out_of_order), ("duplicates", rep.duplicates),
                        ("clock_jumps", rep.clock_jumps)):
        getattr(meta, name)[topic] = value
    if rep.out_of_order:
        warnings.append(f"{path}: {topic}: {rep.out_of_order} header stamps out of order; sorted")
    if rep.duplicates:
        warnings.append(f"{path}: {topic}: {rep.duplicates} duplicate header stamps; the "
                        "first-logged message kept")
    if rep.clock_jumps:
        warnings.append(f"{path}: {topic}: {rep.clock_jumps} header stamps jumped > 1 s from the "
                        "recorder clock; replaced by log time minus the median lag")
    if rep.gaps:
        longest = max(b - a for a, b in rep.gaps)
        warnings.append(f"{path}: {topic}: {len(rep.gaps)} gap(s) in the stamps, longest "
                        f"{longest:.3f} s")


def report_filled_joints(meta: IngestMetadata, warnings: list[str], p: Path, topic: str,
                         names: Sequence[str], missing: np.ndarray, nan_before: np.ndarray,
                         filled: np.ndarray) -> None:
    """Record interpolated positions per joint (J,) in ``meta`` and ``warnings``: samples where
    the joint was absent from the message (``missing``, capped by the NaNs seen before filling)
    go to ``missing_joint_samples``, the other ``filled`` ones to ``nan_samples``."""
    for j, n in enumerate(names):
        absent = int(min(missing[j], nan_before[j]))
        if absent:
            meta.missing_joint_samples[n] = absent
        if filled[j] - absent > 0:
            meta.nan_samples[n] = int(filled[j] - absent)
    if meta.missing_joint_samples:
        warnings.append(f"{p}: {topic}: joints missing from some messages, interpolated: "
                        + ", ".join(f"{k} ({v})" for k, v in meta.missing_joint_samples.items()))
    if meta.nan_samples:
        warnings.append(f"{p}: {topic}: NaN positions interpolated: "
                        + ", ".join(f"{k} ({v})" for k, v in meta.nan_samples.items()))


def _assemble(p: Path, mapping: TopicMapping, names: tuple[str, ...], data: Collected,
              meta: IngestMetadata, warnings: list[str]) -> Telemetry:
    roles = mapping.topics()
    js_topic = roles["joint_states"]
    jb = data.joints
    if jb.stamp_ns.size == 0:
        why = "; ".join(warnings[:2]) or "the topic holds no message"
        raise EmptyLogError(f"{p}: topic {js_topic} has no decodable JointState message ({why}); "
                            "check the log with `swaylab inspect`", path=p, topic=js_topic)
    idx, stamp, rep = align.clean_stamps(jb.stamp_ns, jb.log_ns)
    t = (stamp * 1e-9).astype(np.float64)
    partial = 0
    if idx.size == jb.stamp_ns.size and bool((idx[1:] > idx[:-1]).all()):
        q, qd, eff = jb.position, jb.velocity, jb.effort  # already in order: no copy
    else:
        q, qd, eff = jb.position[idx], jb.velocity[idx], jb.effort[idx]
        rep.duplicates, partial = align.merge_duplicates(q, jb.position, rep)
        align.merge_duplicates(qd, jb.velocity, rep)
        align.merge_duplicates(eff, jb.effort, rep)
        jb.position = jb.velocity = jb.effort = q[:0]  # release the unordered copy
    stamp_report(meta, js_topic, rep, int(jb.stamp_ns.size), warnings, p)
    if partial:
        meta.merged_partial[js_topic] = partial
        warnings.append(f"{p}: {js_topic}: {partial} messages with disjoint joint sets shared "
                        "a stamp with another (one publisher per leg?); merged into one sample")
    never = [n for j, n in enumerate(names) if not np.isfinite(q[:, j]).any()]
    if never:
        absent = [n for n in never if jb.missing[names.index(n)] == jb.stamp_ns.size]
        raise missing_joint_error(p, js_topic, never, bool(absent), meta.joint_log_names,
                                  jb.extra_names, n_joints=len(names),
                                  robot_source=mapping.robot_source)
    if jb.extra_names:
        warnings.append(f"{p}: {js_topic}: ignored {len(jb.extra_names)} names that are not "
                        f"robot joints: {', '.join(sorted(jb.extra_names)[:6])}")
    nan_before = (~np.isfinite(q)).sum(axis=0)
    filled = align.fill_nan(t, q)
    report_filled_joints(meta, warnings, p, js_topic, names, jb.missing, nan_before, filled)
    peak = np.maximum(q.max(axis=0), -q.min(axis=0))  # |q| max without an (N, J) temporary
    deg = [(n, float(peak[j])) for j, n in enumerate(names) if peak[j] > DEGREES_LIMIT_RAD]
    if deg:
        raise degrees_error(p, js_topic, deg)
    for arr, what in ((qd, "velocity"), (eff, "effort")):
        if not np.isfinite(arr).any():
            warnings.append(f"{p}: {js_topic}: no {what} values in the log; {what} is NaN")
        elif align.fill_nan(t, arr).any():
            warnings.append(f"{p}: {js_topic}: missing/NaN {what} values interpolated")
    quat, gyro, accel = _imu(p, roles, data, jb, stamp, meta, warnings)
    meta.time_span_s = (float(t[0]), float(t[-1]))
    meta.duration_s = float(t[-1] - t[0])
    corners = range_series(p, roles.get("corner_heights"), data.ranges.get("corner_heights"),
                      "corner", meta, warnings)
    tires = range_series(p, roles.get("tire_compression"), data.ranges.get("tire_compression"),
                    "tire", meta, warnings)
    return Telemetry(t, stamp, names, q, qd, eff, quat, gyro, accel, corners, tires, meta)


def _imu(p: Path, roles: dict[str, str], data: Collected, jb: object, stamp: np.ndarray,
         meta: IngestMetadata, warnings: list[str]
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = stamp.size
    imu = data.imu
    if imu is None or imu.stamp_ns.size == 0:
        return np.full((n, 4), np.nan), np.full((n, 3), np.nan), np.full((n, 3), np.nan)
    topic = roles["imu"]
    idx, istamp, rep = align.clean_stamps(imu.stamp_ns, imu.log_ns)
    stamp_report(meta, topic, rep, int(imu.stamp_ns.size), warnings, p)
    js = data.joints
    model = align.clock_model(js.stamp_ns, js.log_ns, imu.stamp_ns, imu.log_ns)
    meta.imu_clock_offset_s = model.offset_ns * 1e-9
    meta.imu_clock_drift_ppm = model.drift * 1e6
    if model.max_abs_ns(istamp) > align.OFFSET_APPLY_NS:
        istamp = model.apply(istamp)
        meta.imu_clock_offset_applied = True
        ahead, ppm = -model.offset_ns * 1e-9, -model.drift * 1e6
        warnings.append(f"{p}: {topic}: IMU clock runs {ahead:+.4f} s ahead of the joint clock, "
                        f"drifting {ppm:+.1f} ppm (estimated from recorder times); IMU stamps "
                        "mapped onto the joint clock")
    res = align.resample_imu(stamp, istamp, imu.values[idx])
    if res.dropped:
        meta.dropped[topic] = meta.dropped.get(topic, 0) + res.dropped
        warnings.append(f"{p}: {topic}: {res.dropped} samples with invalid quaternion dropped")
    meta.imu_samples_outside = res.outside
    if res.outside:
        warnings.append(f"{p}: {topic}: {res.outside} joint samples outside the IMU's time span "
                        "have NaN attitude/gyro/accel")
    return res.quat, res.gyro, res.accel


_NUMBER = re.compile(r"(\d+)$")


def range_series(p: Path, topic: str | None, raw: RangeRaw | None, prefix: str,
                 meta: IngestMetadata, warnings: list[str]) -> dict[int, RangeSeries]:
    """One :class:`RangeSeries` per sensor (``header.frame_id`` ``<prefix>_k``) of a Range topic.

    Several sensors may share a topic and a header stamp (the six corner lasers of a round):
    each (stamp, frame_id) is its own reading. Stamps are therefore repaired, sorted and
    de-duplicated per frame_id (a duplicate is the same stamp from the same sensor); the
    topic's counts in ``meta`` are the sums over its sensors, its rate the median rate of one
    sensor (rounds per second). Non-finite ranges are dropped; frame ids without a number are
    ignored.
    """
    if topic is None or raw is None or raw.stamp_ns.size == 0:
        return {}
    frames = np.asarray(raw.frame_ids, dtype=object)
    rep = align.StampReport()
    out: dict[int, RangeSeries] = {}
    unknown: set[str] = set()
    bad_total = 0
    rounds: list[np.ndarray] = []
    for frame in sorted(set(frames.tolist())):
        sel = np.flatnonzero(frames == frame)
        idx, stamp, one = align.clean_stamps(raw.stamp_ns[sel], raw.log_ns[sel])
        rep.out_of_order += one.out_of_order
        rep.duplicates += one.duplicates
        rep.clock_jumps += one.clock_jumps
        values = raw.range_m[sel][idx]
        good = np.isfinite(values)
        bad_total += int((~good).sum())
        m = _NUMBER.search(frame)
        if m is None:
            unknown.add(frame)
            continue
        rounds.append(stamp)
        out[int(m.group(1))] = RangeSeries(frame, (stamp[good] * 1e-9).astype(np.float64),
                                           values[good])
    if rounds:  # the rate of one sensor (rounds per second), not of the topic's messages
        rep.rate_hz = float(np.median([align.stamp_stats(r)[0] for r in rounds]))
    stamp_report(meta, topic, rep, int(raw.stamp_ns.size), warnings, p)  # no gaps: sparse
    if bad_total:
        meta.dropped[topic] = meta.dropped.get(topic, 0) + bad_total
        warnings.append(f"{p}: {topic}: {bad_total} non-finite ranges dropped")
    if unknown:
        warnings.append(f"{p}: {topic}: frame_id(s) {sorted(unknown)} have no {prefix} number "
                        f"(expected '{prefix}_k'); ignored")
    return dict(sorted(out.items()))
