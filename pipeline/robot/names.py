"""Naming conventions of the default hexapod (docs/conventions.md).

In: a leg count. Out: joint names in leg-major order, leg numbers 1..n, the six joint kinds.
Nothing here depends on a URDF: ingest and the log writers use these names to order columns.
"""

from __future__ import annotations

JOINT_KINDS: tuple[str, ...] = (
    "hip_yaw",
    "hip_pitch",
    "knee_pitch",
    "knee_roll",
    "ankle_pitch",
    "ankle_roll",
)
"""The six joints of an ATHLETE leg, proximal to distal."""

N_LEGS_DEFAULT = 6


def joint_name(leg: int, kind: str) -> str:
    """Name of joint ``kind`` of leg ``leg`` (1-based), e.g. ``leg3_knee_pitch``."""
    return f"leg{leg}_{kind}"


def default_joint_names(n_legs: int = N_LEGS_DEFAULT) -> tuple[str, ...]:
    """All joint names in leg-major order: ``leg1_hip_yaw, ..., leg6_ankle_roll`` (36 for 6)."""
    return tuple(joint_name(leg, kind) for leg in range(1, n_legs + 1) for kind in JOINT_KINDS)
