"""The fixed-branch closed-form IK of :func:`pipeline.robot.ik.branch_ik` for targets that do
not change (the sway optimiser's step problem: only the body moves), one body pose per call.

In: a :class:`~pipeline.robot.model.Robot` with ATHLETE-type legs, contact targets (K, 3) {W} m
of the 0-based legs ``leg_index`` (K,), reference angles (K, 6) rad and the
:class:`~pipeline.robot.ik.Branch` to follow, all fixed at construction (:class:`BranchIK`:
ankle targets, hip placements, leg geometry, branch signs); then per call a body rotation
(3, 3) {R} -> {W} and position (3,) m. Out (:meth:`BranchIK.solve`): joint angles (K, 6) rad,
unclipped, and the knee reach measures c2 (K,): the same maths as :func:`branch_ik` (law of
cosines for hip and knee pitch, the world down direction in the shank frame for knee roll and
ankle pitch, the ankle flip nearest the reference; module docstring of
:mod:`pipeline.robot.ik`), with the shank-frame down direction written out,
d = Ry(theta1 + theta2)^T Rz(psi)^T (R_b R_hip)^T (0, 0, -1), instead of two (K, 3, 3)
products, and one d for both ankle flips. Tested equal to :func:`branch_ik` in
``tests/robot/test_ik_branch.py``.
"""

from __future__ import annotations

import numpy as np

from pipeline.robot.ik import Branch, wrap_near
from pipeline.robot.ik_closed import ankle_targets, knee_angles, leg_geometry_table
from pipeline.robot.model import Robot

_SINGULAR_S_AP = 1e-9
"""|d_yz| below which the shank is vertical and the knee roll keeps its reference
(:func:`pipeline.robot.ik_closed.wrist_angles`)."""


class BranchIK:
    """Fixed-branch IK of K leg instances with fixed targets (module docstring)."""

    def __init__(self, robot: Robot, targets: np.ndarray, leg_index: np.ndarray,
                 q_ref: np.ndarray, branch: Branch) -> None:
        li = np.asarray(leg_index, dtype=int)
        self.ankle_w = ankle_targets(robot, np.asarray(targets, float), li)  # (K, 3) {W}
        self.hip_rot = np.array(robot.placement_rot[li, 0], dtype=float)  # (K, 3, 3)
        self.hip_pos = np.array(robot.placement_pos_m[li, 0], dtype=float)  # (K, 3) {R}
        self.geo = leg_geometry_table(robot)[li]  # (K, 5)
        self.q_ref = np.array(q_ref, dtype=float)  # (K, 6)
        self.psi_shift = np.where(branch.psi_flip, np.pi, 0.0)
        self.knee_sign = np.asarray(branch.knee_sign, float)
        self.flips = (np.asarray(branch.ankle_flip, float), -np.asarray(branch.ankle_flip, float))

    def solve(self, r_base: np.ndarray, p_base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K, 6) angles wrapped near the reference (unclipped) and c2 (K,) at the body
        rotation ``r_base`` (3, 3) and position ``p_base`` (3,) m."""
        ref = self.q_ref
        ankle_b = (self.ankle_w - p_base) @ r_base  # R_b^T (a - p), (K, 3)
        ankle_l = np.einsum("kji,kj->ki", self.hip_rot, ankle_b - self.hip_pos)
        psi = wrap_near(np.arctan2(ankle_l[:, 1], ankle_l[:, 0]) + self.psi_shift, ref[:, 0])
        th1, th2, c2 = knee_angles(ankle_l, psi, self.geo, self.knee_sign)
        # world down seen in the hip-yaw frame, then in the shank frame
        g = -(r_base[2] @ self.hip_rot)  # (K, 3) = (R_b R_hip)^T (0, 0, -1)
        cp, sp = np.cos(psi), np.sin(psi)
        h0 = cp * g[:, 0] + sp * g[:, 1]
        pitch = th1 + th2
        ct, st = np.cos(pitch), np.sin(pitch)
        d0 = ct * h0 - st * g[:, 2]
        d1 = cp * g[:, 1] - sp * g[:, 0]
        d2 = st * h0 + ct * g[:, 2]
        s_ap = np.hypot(d1, d2)
        singular = s_ap < _SINGULAR_S_AP
        q = np.empty((len(ref), 6))
        q[:, 0] = psi
        q[:, 1] = th1
        q[:, 2] = th2
        q[:, 5] = ref[:, 5]
        q[:, 1:3] = wrap_near(q[:, 1:3], ref[:, 1:3])
        best: np.ndarray | None = None
        best_dist = np.zeros(0)
        for flip in self.flips:
            wrist = np.empty((len(ref), 2))
            wrist[:, 0] = np.where(singular, ref[:, 3], np.arctan2(flip * d1, -flip * d2))
            wrist[:, 1] = np.arctan2(flip * s_ap, d0)
            wrist = wrap_near(wrist, ref[:, 3:5])
            dist = np.linalg.norm(wrist - ref[:, 3:5], axis=1)
            if best is None:
                best, best_dist = wrist, dist
            else:
                best = np.where((dist < best_dist)[:, None], wrist, best)
        assert best is not None
        q[:, 3:5] = best
        return q, c2
