"""The commanded body pose whose pose after sag is a given (logged) one (thesis §2.2.2).

In: a robot, a logged body pose (7,) x y z qx qy qz qw in {W} (as measured: after sag), the
contact targets (L, 3) m {W} with tire heights (L,) m (inf: in the air), reference joint
angles (J,) rad and the springs. Out: the commanded pose (7,), its joint angles (J,) and the
remaining mismatch (:func:`unsagged_pose`).

The planner's spring-mass evaluation (:func:`pipeline.statics.pose.pose_statics`) sags a
commanded pose; this inverts it by a fixed-point iteration, exact to the model (unlike the
rigid plane fit of :func:`pipeline.statics.sag.presag_pose`, which needs the measured forces).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.robot.ik import solve_ik
from pipeline.robot.model import Robot
from pipeline.statics.pose import pose_statics
from pipeline.statics.springs import Springs

UNSAG_ITERATIONS = 8
UNSAG_TOL_M = 1e-9


def unsagged_pose(robot: Robot, logged_pose: np.ndarray, contacts_world_m: np.ndarray,
                  lift_m: np.ndarray, q_ref: np.ndarray, springs: Springs
                  ) -> tuple[np.ndarray, np.ndarray, float]:
    """The commanded pose (7,) whose pose after sag is ``logged_pose`` (7,), its joint angles
    (J,) and the remaining mismatch (m, rad): fixed-point iteration p <- p + (logged -
    sagged(p)) on position and attitude (the sag changes little between iterates), each
    iterate's joint angles by IK to the footfalls ``contacts_world_m`` (L, 3) with tire
    heights ``lift_m`` (L,) (inf: in the air). Raises UnreachableError if an iterate cannot
    reach the footfalls."""
    target = np.asarray(logged_pose, dtype=float)
    rot_t = Rotation.from_quat(target[3:])
    pose = target.copy()
    err = float("inf")
    q = np.asarray(q_ref, dtype=float)
    for _ in range(UNSAG_ITERATIONS):
        q = solve_ik(robot, pose, contacts_world_m[None], q)[0]
        st = pose_statics(robot, pose, q[None], springs=springs, lift_m=lift_m[None])
        used = st.base_pose_used[0]
        d_rot = rot_t * Rotation.from_quat(used[3:]).inv()
        err = max(float(np.abs(target[:3] - used[:3]).max()), float(d_rot.magnitude()))
        if err < UNSAG_TOL_M:
            break
        pose = np.concatenate([pose[:3] + target[:3] - used[:3],
                               (d_rot * Rotation.from_quat(pose[3:])).as_quat()])
    return pose, q, err
