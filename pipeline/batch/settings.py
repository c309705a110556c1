"""The settings every log of a batch is processed with, and their fingerprint for resuming.

In: the springs (from ``--springs FILE``, from ``--calibration LOG``, or None for the estimate
stage's default), where they came from, the payload and the topic mapping. Out: a frozen
:class:`BatchSettings` whose :meth:`~BatchSettings.fingerprint` (SHA-256 of the canonical JSON
of the values, not of file names: the mapping's topics, its joint renames and the bytes of its
``.msg`` files) decides whether an earlier result in the output directory can be kept.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

from pipeline import __version__
from pipeline.batch.hashing import settings_hash
from pipeline.errors import UsageError
from pipeline.ingest import TopicMapping
from pipeline.ingest.errors import MappingError
from pipeline.statics.springs import Springs


def springs_values(springs: Springs) -> dict[str, Any]:
    """The spring constants as plain lists (N/m; ``f_break_n`` N), for hashing and JSON."""
    out: dict[str, Any] = {"model": springs.model}
    for key, arr in (("k_xx", springs.k_xx_n_per_m), ("k_yy", springs.k_yy_n_per_m),
                     ("k_zz", springs.k_zz_n_per_m), ("k_zz2", springs.k_zz2_n_per_m),
                     ("f_break_n", springs.f_break_n)):
        if arr is not None:
            out[key] = [float(x) for x in arr]
    return out


@dataclass(frozen=True, eq=False)
class BatchSettings:
    """What every log is estimated with.

    springs: per-foot stiffness, or None (the estimate stage's documented default).
    springs_source: human-readable origin (``"default"``, ``"file springs.toml"``,
    ``"calibration cal.mcap"``); shown on the pages, not hashed. payload_kg: payload on the
    chassis, kg (>= 0). mapping: the topic mapping ingest reads every log with (default:
    the topics of docs/formats.md). window_s: the estimate's window, s. robot_file: the robot
    file's absolute path as text, which every worker loads (:func:`pipeline.batch.task.
    worker_robot`; None: the shipped ATHLETE); robot: that robot's identity
    (:func:`pipeline.robot.identity.robot_identity`, hashed: its URDF's SHA-256 included;
    empty for the shipped ATHLETE, so that earlier batches of it are still resumed).
    """

    springs: Springs | None = None
    springs_source: str = "default"
    payload_kg: float = 0.0
    mapping: TopicMapping = field(default_factory=TopicMapping)
    window_s: float = 300.0
    """The estimate's window, s (:func:`pipeline.estimate.estimate_log`)."""
    robot_file: str | None = None
    robot: dict[str, Any] = field(default_factory=dict)
    ground: str = "auto"
    """The estimate's ground model (:mod:`pipeline.estimate.terrain`); hashed when not
    ``auto`` (without a given IMU mounting ``auto`` is the flat ground earlier batches
    assumed, so their results are still resumed)."""
    imu_mounting_rotvec_rad: tuple[float, float, float] | None = None
    """The IMU's mounting in {R}, rad (the springs file's ``[imu]`` table; None: measured
    from each log); hashed when given."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.payload_kg) and self.payload_kg >= 0):
            raise UsageError(f"--payload {self.payload_kg:g}: must be a finite mass >= 0 kg")

    def values(self) -> dict[str, Any]:
        """The hashed values: springs, payload, window, topic mapping (topics, joint renames,
        .msg files), the robot and the swaylab version.

        Raises:
            MappingError: a ``.msg`` file of the mapping cannot be read.
        """
        return dict(self._values)

    @cached_property
    def _values(self) -> dict[str, Any]:
        """:meth:`values`, computed once (the ``.msg`` files are read here)."""
        return {"springs": None if self.springs is None else springs_values(self.springs),
                "payload_kg": float(self.payload_kg), "window_s": float(self.window_s),
                "topics": self.mapping.topics(),
                "joint_names": dict(self.mapping.joint_names),
                "msg_files": [[name, _file_digest(path)] for name, path
                              in self.mapping.msg_files],
                "robot": dict(self.robot) or None,
                "swaylab_version": __version__,
                **({} if self.ground == "auto" else {"ground": self.ground}),
                **({} if self.imu_mounting_rotvec_rad is None else
                   {"imu_mounting_rotvec_rad": [float(v) for v in
                                                self.imu_mounting_rotvec_rad]})}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the values, their source and the fingerprint."""
        return {**self.values(), "springs_source": self.springs_source,
                "robot_file": self.robot_file, "fingerprint": self.fingerprint()}

    def fingerprint(self) -> str:
        """SHA-256 hex of the canonical JSON of :meth:`values`."""
        return settings_hash(self.values())

    def describe_difference(self, other: dict[str, Any]) -> str:
        """Which values differ from ``other`` (an earlier :meth:`to_dict`), in words."""
        mine = self.values()
        parts = []
        for key, label in (("payload_kg", "payload"), ("window_s", "window"),
                           ("springs", "springs"),
                           ("topics", "topics"), ("joint_names", "joint names"),
                           ("msg_files", ".msg files"), ("robot", "robot"),
                           ("ground", "ground"), ("imu_mounting_rotvec_rad", "IMU mounting"),
                           ("swaylab_version", "swaylab version")):
            if other.get(key) != mine.get(key):
                if key == "springs":
                    parts.append(f"springs {other.get('springs_source', '?')} -> "
                                 f"{self.springs_source}")
                elif key == "robot":
                    parts.append(f"robot {(other.get('robot') or {}).get('name', 'ATHLETE')} -> "
                                 f"{self.robot.get('name', 'ATHLETE')}")
                else:
                    parts.append(f"{label} {other.get(key)!r} -> {mine.get(key)!r}")
        return ", ".join(parts) or "settings differ"


def _file_digest(path: Any) -> str:
    try:
        with open(path, "rb") as f:
            return hashlib.sha256(f.read()).hexdigest()
    except OSError as err:
        raise MappingError(f"{path}: cannot read the message definition ({err.strerror}); fix "
                           "the mapping's [types] or --msg", path=path) from err
