"""Logged footfalls of a walk: the input of prediction over logged footfalls.

In: nothing (plain containers) or a :class:`~pipeline.gait.skeleton.GaitPlan`
(:func:`walk_footfalls_from_plan`). Out: :class:`WalkFootfalls` -- the body pose and every
foot's contact point at the start, then per step the stepping leg and where its foot is planted
(:class:`StepFootfall`), validated by :meth:`WalkFootfalls.check`. Poses are x y z qx qy qz qw
of {R} in {W} (m, unit quaternion); points in {W}, m.

Three body poses, one name each (thesis §2.2.2):

- ``base_pose_logged``: the pose as measured, what the log shows (the estimate's
  ``base_pose``): with compliant tires the body *after* sag.
- ``base_pose_commanded``: the pose the robot was commanded to, before sag (rigid tires);
  the planner's waypoints are commanded poses and its spring-mass evaluation sags them.
- ``base_pose_sagged``: the planner's model of the pose after sag of a commanded pose
  (:func:`pipeline.statics.pose.pose_statics`' ``base_pose_used``); set beside a logged pose
  it tells how well the model explains the log.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pipeline.gait.errors import FootfallsError
from pipeline.gait.skeleton import GaitPlan


@dataclass(frozen=True, eq=False)
class StepFootfall:
    """One step: 1-based ``leg``; ``contact_world_m`` (3,) m in {W} where its foot is planted
    at the end of the step (NaN: the log never shows it planted; the step is then not
    predicted). Optional body poses at the step's lift (7,) x y z qx qy qz qw in {W}
    (module docstring): ``base_pose_logged`` as measured (after sag) and
    ``base_pose_commanded`` before sag; ``base_pose_commanded_at_plant`` the commanded pose
    when the foot is set down (differs where the body moves during the swing; None: the
    same). The planner uses the commanded ones where the thesis' body rule cannot reach the
    footfalls (:mod:`pipeline.gait.walkschedule`); without them, the commanded pose that
    sags onto the logged one. ``lift_height_m`` (optional, m): the stepping tire's clearance
    over its footfalls during the swing as the log shows it; such a step is then walked at
    that clearance (default: the planner's)."""

    leg: int
    contact_world_m: np.ndarray
    base_pose_logged: np.ndarray | None = None
    base_pose_commanded: np.ndarray | None = None
    base_pose_commanded_at_plant: np.ndarray | None = None
    lift_height_m: float | None = None


@dataclass(frozen=True, eq=False)
class WalkFootfalls:
    """A walk: ``initial_base_pose`` (7,) in {W}; ``initial_contacts_world_m`` (L, 3) m, the
    contact points of all feet at the start; ``steps`` in order; ``heading_world_rad``
    (optional) the walking direction in {W} (default: inferred, module docstring)."""

    initial_base_pose: np.ndarray
    initial_contacts_world_m: np.ndarray
    steps: tuple[StepFootfall, ...]
    heading_world_rad: float | None = field(default=None)

    def check(self, n_legs: int) -> None:
        """Raise FootfallsError naming the field or step that cannot be a walk."""
        pose = np.asarray(self.initial_base_pose, dtype=float)
        if pose.shape != (7,) or not np.isfinite(pose).all():
            raise FootfallsError(f"initial_base_pose must be 7 finite numbers (x y z qx qy qz "
                                 f"qw), got shape {pose.shape}")
        if not np.linalg.norm(pose[3:]) > 1e-9:
            raise FootfallsError("initial_base_pose has a zero quaternion")
        c0 = np.asarray(self.initial_contacts_world_m, dtype=float)
        if c0.shape != (n_legs, 3) or not np.isfinite(c0).all():
            raise FootfallsError(f"initial_contacts_world_m must be ({n_legs}, 3) finite m, "
                                 f"got shape {c0.shape}")
        if not self.steps:
            raise FootfallsError("the walk has no steps; give at least one StepFootfall")
        for k, st in enumerate(self.steps, start=1):
            if not 1 <= int(st.leg) <= n_legs:
                raise FootfallsError(f"step {k}: leg {st.leg} does not exist (legs 1..{n_legs})")
            c = np.asarray(st.contact_world_m, dtype=float)
            if c.shape != (3,) or np.isinf(c).any():
                raise FootfallsError(f"step {k} (leg {st.leg}): contact_world_m must be 3 "
                                     f"numbers (NaN: not planted), got shape {c.shape}")
            h = st.lift_height_m
            if h is not None and not (np.isfinite(h) and h > 0):
                raise FootfallsError(f"step {k} (leg {st.leg}): lift_height_m must be > 0 m, "
                                     f"got {h!r}")
            for name in ("base_pose_logged", "base_pose_commanded",
                         "base_pose_commanded_at_plant"):
                p = getattr(st, name)
                if p is not None and (np.shape(p) != (7,) or np.isinf(p).any()):
                    raise FootfallsError(f"step {k} (leg {st.leg}): {name} must be 7 numbers "
                                         f"(x y z qx qy qz qw), got shape {np.shape(p)}")
        if self.heading_world_rad is not None and not np.isfinite(self.heading_world_rad):
            raise FootfallsError(f"heading_world_rad must be finite, got "
                                 f"{self.heading_world_rad!r}")


def walk_footfalls_from_plan(plan: GaitPlan) -> WalkFootfalls:
    """The footfalls of a swaylab plan (its start, and each plant's footfall) with the
    plan's (commanded) body pose at each lift as ``base_pose_commanded`` and at each plant
    as ``base_pose_commanded_at_plant``."""
    lifts = [m for m in plan.moves if m.kind == "lift"]
    plants = [m for m in plan.moves if m.kind == "plant"]
    steps = []
    for lift, plant in zip(lifts, plants, strict=True):
        assert lift.leg is not None
        steps.append(StepFootfall(leg=lift.leg,
                                  contact_world_m=plant.goal.contacts_world_m[lift.leg - 1],
                                  base_pose_commanded=lift.goal.base_pose,
                                  base_pose_commanded_at_plant=plant.goal.base_pose))
    first = plan.moves[0].start
    return WalkFootfalls(initial_base_pose=first.base_pose,
                         initial_contacts_world_m=first.contacts_world_m, steps=tuple(steps))
