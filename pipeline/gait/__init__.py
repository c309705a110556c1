"""Gait planning and prediction (thesis ch. 3-6).

In: a :class:`~pipeline.robot.model.Robot` and a scenario (distance, heading, step length,
payload, friction, springs, DOF subset). Out: gait skeletons (:mod:`pipeline.gait.skeleton`) of
the reference gait (:mod:`~pipeline.gait.reference`) and the optimised gaits
(:mod:`~pipeline.gait.sway`, :mod:`~pipeline.gait.swaylp`), their predicted per-move torque
cost, stability margins and tolerances (:mod:`~pipeline.gait.evaluate`), the null-space LP
(:mod:`~pipeline.gait.lp`), payload capacity (:mod:`~pipeline.gait.payload`), the whole
prediction of the six approaches (:mod:`~pipeline.gait.predict`) and the same over the footfalls
of a logged walk (:mod:`~pipeline.gait.footfalls`: ``predict_walk``).
"""

from pipeline.gait.reference import check_plan, plan_reference_gait
from pipeline.gait.skeleton import GaitPlan, Move, Waypoint, sample_move
from pipeline.gait.sway import optimise_sway, plan_sway_gait

__all__ = ["GaitPlan", "Move", "Waypoint", "check_plan", "optimise_sway", "plan_reference_gait",
           "plan_sway_gait", "sample_move"]
