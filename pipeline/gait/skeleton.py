"""The gait skeleton: the contract between the gait planner and its users (simulator, report).

In: nothing (plain containers). Out: frozen dataclasses describing a planned gait as a list of
moves, each from a start to a goal :class:`Waypoint`, plus JSON-safe ``to_dict``/``from_dict``.
The simulator, the truth sidecar and the report read these fields: extend them, keep them.

Shapes: J joints, L legs. Poses are x y z qx qy qz qw of {R} in {W} (m, unit quaternion).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

MoveKind = Literal["lift", "swing", "plant", "shift"]
MOVE_SYMBOLS = {"lift": "↑", "swing": "→", "plant": "↓", "shift": "↔"}


@dataclass(frozen=True, eq=False)
class Waypoint:
    """One robot configuration of a gait.

    base_pose : (7,) body pose in {W}. q_rad : (J,) joint angles, rad.
    contacts_world_m : (L, 3) target contact point of every foot in {W}, m (planted feet: their
        footfall; a moving foot: where its tire bottom is at this waypoint).
    lift_m : (L,) height of each tire bottom above the ground, m (0 = planted).
    """

    base_pose: np.ndarray
    q_rad: np.ndarray
    contacts_world_m: np.ndarray
    lift_m: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict of lists."""
        return {"base_pose": self.base_pose.tolist(), "q_rad": self.q_rad.tolist(),
                "contacts_world_m": self.contacts_world_m.tolist(), "lift_m": self.lift_m.tolist()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Waypoint:
        """Inverse of :meth:`to_dict`."""
        return cls(base_pose=np.asarray(d["base_pose"], float), q_rad=np.asarray(d["q_rad"], float),
                   contacts_world_m=np.asarray(d["contacts_world_m"], float),
                   lift_m=np.asarray(d["lift_m"], float))


@dataclass(frozen=True, eq=False)
class Move:
    """One move of the skeleton: ``kind`` of 1-based ``leg`` (None for a body shift)."""

    index: int
    step: int
    kind: MoveKind
    leg: int | None
    start: Waypoint
    goal: Waypoint

    @property
    def label(self) -> str:
        """Thesis shorthand, e.g. ``↑6``, ``→6``, ``↓6``, ``↔``."""
        return MOVE_SYMBOLS[self.kind] + ("" if self.leg is None else str(self.leg))

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return {"index": self.index, "step": self.step, "kind": self.kind, "leg": self.leg,
                "label": self.label, "start": self.start.to_dict(), "goal": self.goal.to_dict()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Move:
        """Inverse of :meth:`to_dict`."""
        return cls(index=int(d["index"]), step=int(d["step"]), kind=d["kind"],
                   leg=None if d["leg"] is None else int(d["leg"]),
                   start=Waypoint.from_dict(d["start"]), goal=Waypoint.from_dict(d["goal"]))


@dataclass(frozen=True, eq=False)
class GaitPlan:
    """A planned gait: kind ("reference", "sway", ...), the leg sequence and every move."""

    kind: str
    robot_name: str
    payload_kg: float
    sequence: tuple[int, ...]
    step_length_m: float
    lift_height_m: float
    moves: tuple[Move, ...]
    distance_m: float = 0.0
    heading_rad: float = 0.0

    @property
    def n_steps(self) -> int:
        """Number of steps (moves of kind ``lift``)."""
        return sum(1 for m in self.moves if m.kind == "lift")

    def waypoints(self) -> tuple[Waypoint, ...]:
        """The start of the first move followed by every move's goal (len(moves) + 1)."""
        return (self.moves[0].start, *(m.goal for m in self.moves))

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return {"kind": self.kind, "robot_name": self.robot_name, "payload_kg": self.payload_kg,
                "sequence": list(self.sequence), "step_length_m": self.step_length_m,
                "lift_height_m": self.lift_height_m, "distance_m": self.distance_m,
                "heading_rad": self.heading_rad, "moves": [m.to_dict() for m in self.moves]}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> GaitPlan:
        """Inverse of :meth:`to_dict`."""
        return cls(kind=str(d["kind"]), robot_name=str(d["robot_name"]),
                   payload_kg=float(d["payload_kg"]), sequence=tuple(int(s) for s in d["sequence"]),
                   step_length_m=float(d["step_length_m"]), lift_height_m=float(d["lift_height_m"]),
                   moves=tuple(Move.from_dict(m) for m in d["moves"]),
                   distance_m=float(d.get("distance_m", 0.0)),
                   heading_rad=float(d.get("heading_rad", 0.0)))


def sample_move(move: Move, fractions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Interpolate a move at ``fractions`` (K,) in [0, 1]: the simulator's rule.

    Returns base poses (K, 7) (position linear, orientation slerp), contact targets (K, L, 3)
    and lift heights (K, L), all linear between ``move.start`` and ``move.goal``. Joint angles
    are not interpolated: callers solve the leg IK at each sample.
    """
    from scipy.spatial.transform import Rotation, Slerp

    s = np.asarray(fractions, dtype=float)
    a, b = move.start, move.goal
    pos = a.base_pose[:3] + s[:, None] * (b.base_pose[:3] - a.base_pose[:3])
    slerp = Slerp([0.0, 1.0], Rotation.from_quat(np.stack([a.base_pose[3:], b.base_pose[3:]])))
    quat = slerp(np.clip(s, 0.0, 1.0)).as_quat()
    contacts = a.contacts_world_m + s[:, None, None] * (b.contacts_world_m - a.contacts_world_m)
    lift = a.lift_m + s[:, None] * (b.lift_m - a.lift_m)
    return np.concatenate([pos, quat], axis=1), contacts, lift
