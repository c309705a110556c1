"""Leg inverse kinematics, batched: the closed form of the ATHLETE leg, and the one entry
point (:func:`solve_ik`, :func:`leg_ik`) that uses it where every leg has ATHLETE's topology
(:func:`has_closed_form`) and the numerical DLS IK of :mod:`pipeline.robot.ik_numeric` for
any other leg (n = 2..7 revolute joints).

Closed form in: a :class:`~pipeline.robot.model.Robot` with ATHLETE-type legs (hip yaw z;
hip pitch y; knee pitch y; knee roll x about the shank; ankle pitch y; ankle roll x about the
foot link, the roll joints coincident with the pitch joint before them), base poses (N, 7),
contact-point targets (N, 3) in {W} (m) and reference joint angles (N, n) or (n,) rad.
Out: joint angles (N, n) rad within limits, on the branch nearest the reference
(:func:`leg_ik`, :func:`solve_ik`); or, for K leg instances at one body pose, the angles on
a fixed branch, unclipped, with the knee's reach measure (:func:`find_branch`,
:func:`branch_ik`: what the sway optimiser follows, its derivative in
:mod:`pipeline.robot.ik_rates`). Both evaluate the same closed form (:func:`knee_angles`,
:func:`wrist_angles`).

Foot-link orientation policy: the foot link (ankle roll -> wheel centre) points straight down
along world -z, so the wheel centre sits one wheel radius above the contact point and the
ankle one foot-link length above the wheel centre. Knee roll and ankle pitch realise that
direction; ankle roll spins the wheel about the (vertical) foot link, moves neither the wheel
centre nor the contact point, and is kept at its reference value (it steers the wheel).
Up to eight branches (hip yaw +-pi, knee up/down, ankle flip), plus hip yaw +-2pi where its
limits allow, are evaluated; the one within limits nearest (Euclidean in rad) the reference
is returned. A target no branch reaches raises :class:`~pipeline.errors.UnreachableError`.

Closed form, per leg in its hip-yaw frame {L}: the ankle target a (the contact point raised by
the wheel radius and the foot link) gives the hip yaw psi = atan2(a_y, a_x) (or + pi); in the
leg's vertical plane, u = radial - hp_x, w = a_z - hp_z, the law of cosines
c2 = (u^2 + w^2 - l1^2 - l2^2) / (2 l1 l2) (reachable iff |c2| <= 1) gives the knee
phi2 = +-acos(c2) and phi1 = atan2(w, u) - atan2(l2 sin phi2, l1 + l2 cos phi2), so hip pitch
-phi1 and knee pitch -phi2; the world down direction seen in the shank frame d gives knee roll
atan2(f d_y, -f d_z) and ankle pitch atan2(f |d_yz|, d_x) (f = +-1, the ankle flip).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.errors import RobotModelError, UnreachableError
from pipeline.robot.ik_closed import (
    ankle_in_hip_frame,
    ankle_targets,
    closed_form_ik,
    knee_angles,
    leg_geometry,
    leg_geometry_table,
    wrist_angles,
)
from pipeline.robot.ik_numeric import numeric_leg_ik
from pipeline.robot.ik_numeric_rates import NumericBranch, numeric_branch_ik, numeric_find_branch
from pipeline.robot.model import Robot
from pipeline.robot.rotations import check_base_pose

_CLOSED_FORM: weakref.WeakKeyDictionary[Robot, bool] = weakref.WeakKeyDictionary()


def has_closed_form(robot: Robot) -> bool:
    """True when every leg of ``robot`` has ATHLETE's topology (:func:`leg_geometry`), so the
    closed form applies; otherwise the IK is numerical (:mod:`pipeline.robot.ik_numeric`).
    Decided once per (immutable) robot."""
    known = _CLOSED_FORM.get(robot)
    if known is None:
        try:
            leg_geometry_table(robot)
            known = True
        except RobotModelError:
            known = False
        _CLOSED_FORM[robot] = known
    return known


def numeric_reference(robot: Robot) -> np.ndarray:
    """(J,) rad: the default reference (warm start) of the numerical IK, the robot file's
    ``[stand]`` angles (zeros for a robot without)."""
    q = np.asarray(robot.stand_q_rad, dtype=float)
    return q if q.size else np.zeros(robot.n_joints)


def _numeric_ik(robot: Robot, base_pose: np.ndarray, contacts: np.ndarray,
                legs: tuple[int, ...], q_ref: np.ndarray) -> np.ndarray:
    """Numerical IK (:func:`pipeline.robot.ik_numeric.numeric_leg_ik`) of the 1-based
    ``legs`` for contacts (N, len(legs), 3) {W} m and reference angles (N, J) rad: the
    joint angles (N, len(legs) * n) rad, leg-major."""
    n = robot.joints_per_leg
    pose = check_base_pose(base_pose)
    n_s = max(len(contacts), len(pose))
    li = np.array(legs, dtype=int) - 1
    q_ref_legs = np.broadcast_to(q_ref, (n_s, robot.n_joints)).reshape(n_s, robot.n_legs, n)
    q = numeric_leg_ik(robot, np.broadcast_to(pose, (n_s, 7)),
                       np.broadcast_to(contacts, (n_s, len(li), 3)), li, q_ref_legs[:, li])
    return q.reshape(n_s, len(li) * n)


def leg_ik(robot: Robot, leg: int, base_pose: np.ndarray, contact_world_m: np.ndarray,
           q_ref_rad: np.ndarray | None = None) -> np.ndarray:
    """Joint angles (N, n) rad placing 1-based leg ``leg``'s contact point at the targets.

    ``base_pose`` (N, 7) or (7,); ``contact_world_m`` (N, 3) or (3,) in {W}, m;
    ``q_ref_rad`` (N, n) or (n,) rad, default zeros. ATHLETE-type legs: every branch (module
    docstring) is evaluated; the nearest within limits is returned, clipped to them. Other
    legs: the numerical IK warm-started at ``q_ref_rad`` (default the robot's stand angles,
    :func:`numeric_reference`) (:mod:`pipeline.robot.ik_numeric`).
    Raises UnreachableError naming the leg and the first sample that no branch reaches.
    """
    li = leg - 1
    sl = robot.leg_slice(leg)
    if not has_closed_form(robot):
        target = np.atleast_2d(np.asarray(contact_world_m, dtype=float))
        ref = np.atleast_2d(numeric_reference(robot)[sl] if q_ref_rad is None
                            else np.asarray(q_ref_rad, dtype=float))
        q_full = np.zeros((len(ref), robot.n_joints))
        q_full[:, sl] = ref
        return _numeric_ik(robot, base_pose, target[:, None], (leg,), q_full)
    leg_geometry(robot, li)  # RobotModelError for another topology
    target = np.atleast_2d(np.asarray(contact_world_m, dtype=float))
    pose = check_base_pose(base_pose)
    n_s = max(len(target), len(pose))
    target = np.ascontiguousarray(np.broadcast_to(target, (n_s, 3)))
    pose = np.ascontiguousarray(np.broadcast_to(pose, (n_s, 7)))
    q_ref = np.zeros(6) if q_ref_rad is None else np.asarray(q_ref_rad, dtype=float)
    q_ref = np.broadcast_to(np.atleast_2d(q_ref), (n_s, 6))
    if not np.all(np.isfinite(target)):
        raise UnreachableError(f"leg {leg}: contact target contains NaN or inf")
    q, ok, ankle_l = closed_form_ik(robot, np.full(n_s, li), pose, target, q_ref)
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        raise UnreachableError(_unreachable(leg, target[i], i, ankle_l[i],
                                            leg_geometry_table(robot)[li]))
    return q


def _unreachable(leg: int, target: np.ndarray, i: int, ankle_l: np.ndarray, geo: np.ndarray
                 ) -> str:
    """The message of a target (3,) no branch reaches (sample ``i``; ankle in {L}, geometry row)."""
    radial = float(np.hypot(ankle_l[0], ankle_l[1]))
    span = float(np.hypot(radial - geo[0], ankle_l[2] - geo[1]))
    max_reach = float(geo[2] + geo[3])
    why = (f"hip-pitch-to-ankle distance {span:.4f} m exceeds the reach {max_reach:.4f} m"
           if span > max_reach + 1e-9 else "every branch violates a joint limit")
    return (f"leg {leg}: contact target {np.round(target, 4).tolist()} m (sample {i}) is "
            f"unreachable: {why}; move the footfall or the body")


def solve_ik(robot: Robot, base_pose: np.ndarray, contacts_world_m: np.ndarray,
             q_ref_rad: np.ndarray | None = None, legs: tuple[int, ...] | None = None
             ) -> np.ndarray:
    """Joint angles (N, J) rad for contact targets (N, L, 3) of every leg (or of ``legs``,
    1-based; the other legs keep ``q_ref_rad``). ``q_ref_rad`` (N, J) or (J,), default zeros
    (legs without the closed form: the stand angles). ATHLETE-type legs use the closed form
    leg by leg; other legs the numerical IK, every requested leg in one batch
    (:func:`leg_ik`)."""
    contacts = np.asarray(contacts_world_m, dtype=float)
    if contacts.ndim == 2:
        contacts = contacts[None]
    n_s = contacts.shape[0]
    q_ref = (np.asarray(q_ref_rad, float) if q_ref_rad is not None
             else np.zeros(robot.n_joints) if has_closed_form(robot)
             else numeric_reference(robot))
    q = np.array(np.broadcast_to(np.atleast_2d(q_ref), (n_s, robot.n_joints)))
    if not has_closed_form(robot):
        chosen = legs or tuple(range(1, robot.n_legs + 1))
        for leg in chosen:
            robot.leg_slice(leg)  # RobotModelError for a leg that does not exist
        cols = np.concatenate([np.arange(robot.n_joints)[robot.leg_slice(leg)]
                               for leg in chosen])
        q[:, cols] = _numeric_ik(robot, base_pose, contacts[:, np.array(chosen) - 1], chosen, q)
        return q
    chosen = legs or tuple(range(1, robot.n_legs + 1))
    ok, ankle_l = _closed_form_legs(robot, base_pose, contacts, q, chosen)
    for k, leg in enumerate(chosen):  # the first leg (in order) that fails, as leg by leg
        if not np.all(np.isfinite(contacts[:, leg - 1])):
            raise UnreachableError(f"leg {leg}: contact target contains NaN or inf")
        if not ok[k].all():
            i = int(np.flatnonzero(~ok[k])[0])
            raise UnreachableError(_unreachable(leg, contacts[i, leg - 1], i, ankle_l[k, i],
                                                leg_geometry_table(robot)[leg - 1]))
    return q


def _closed_form_legs(robot: Robot, base_pose: np.ndarray, contacts: np.ndarray,
                      q: np.ndarray, legs: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """The closed form of the 1-based ``legs`` for every sample in one batch: ``q`` (N, J)
    (reference angles in, solutions out, in place) for contacts (N, L, 3) {W} m at base poses
    (N, 7) or (7,). Returns ok (len(legs), N) (False also for a non-finite target) and the
    ankles in {L} (len(legs), N, 3)."""
    leg_geometry_table(robot)  # RobotModelError for another topology
    n_s = contacts.shape[0]
    pose = np.broadcast_to(check_base_pose(base_pose), (n_s, 7))
    li = np.array(legs, dtype=int) - 1
    n = robot.joints_per_leg
    cols = (li[:, None] * n + np.arange(n)[None]).ravel()
    target = contacts[:, li].transpose(1, 0, 2).reshape(-1, 3)  # leg-major rows
    finite = np.isfinite(target).all(axis=1)
    q_ref = q[:, cols].reshape(n_s, len(li), n).transpose(1, 0, 2).reshape(-1, n)
    rows = np.flatnonzero(finite)
    q_leg, ok_f, ankle_f = closed_form_ik(robot, np.repeat(li, n_s)[rows],
                                          np.tile(pose, (len(li), 1))[rows], target[rows],
                                          q_ref[rows])
    out, ok, ankle_l = q_ref.copy(), np.zeros(len(target), bool), np.zeros((len(target), 3))
    out[rows], ok[rows], ankle_l[rows] = q_leg, ok_f, ankle_f
    q[:, cols] = out.reshape(len(li), n_s, n).transpose(1, 0, 2).reshape(n_s, -1)
    return ok.reshape(len(li), n_s), ankle_l.reshape(len(li), n_s, 3)


def solve_ik_reachable(robot: Robot, base_pose: np.ndarray, contacts_world_m: np.ndarray,
                       q_ref_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`solve_ik` of every leg without raising: joint angles (N, J) rad and ok (N,),
    True where every leg of the sample is reached within limits (where :func:`solve_ik` of
    that sample alone would not raise; the angles of the other samples are meaningless).
    Closed form: one batch; other legs: the numerical IK in one batch, sample by sample
    only when some sample is not reached."""
    contacts = np.asarray(contacts_world_m, dtype=float)
    n_s = contacts.shape[0]
    q = np.array(np.broadcast_to(np.atleast_2d(np.asarray(q_ref_rad, float)),
                                 (n_s, robot.n_joints)))
    if has_closed_form(robot):
        ok, _ = _closed_form_legs(robot, base_pose, contacts, q,
                                  tuple(range(1, robot.n_legs + 1)))
        return q, np.asarray(ok.all(axis=0), bool)
    try:  # the numerical IK: one batch when every sample is reached (the usual case)
        return solve_ik(robot, base_pose, contacts, q), np.ones(n_s, bool)
    except UnreachableError:
        pass
    pose = np.broadcast_to(check_base_pose(base_pose), (n_s, 7))
    ok_s = np.ones(n_s, bool)
    for i in range(n_s):
        try:
            q[i] = solve_ik(robot, pose[i], contacts[i:i + 1], q[i])[0]
        except UnreachableError:
            ok_s[i] = False
    return q, ok_s


# -- a fixed branch, for K leg instances at one body pose (the sway optimiser) ----------------

TWO_PI = 2.0 * np.pi


def wrap_near(angle: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``angle`` moved by a multiple of 2 pi to within pi of ``ref`` (broadcast), rad."""
    return angle + TWO_PI * np.round((ref - angle) / TWO_PI)


@dataclass(frozen=True)
class Branch:
    """IK branch of K instances: hip yaw flipped (K,) bool, knee sign (K,), ankle flip (K,)."""

    psi_flip: np.ndarray
    knee_sign: np.ndarray
    ankle_flip: np.ndarray


def _on_branch(robot: Robot, base_pose: np.ndarray, targets: np.ndarray, leg_index: np.ndarray,
               q_ref: np.ndarray, psi_flip: np.ndarray, knee_sign: np.ndarray,
               ankle_flip: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(K, 6) angles wrapped near ``q_ref`` (unclipped) and c2 (K,) on the given branch; of
    the two ankle flips the one whose knee roll and ankle pitch are nearest the reference, so
    they stay continuous through AP = 0 (the wrist singularity, where a fixed flip would jump
    KR by pi)."""
    r_b = Rotation.from_quat(base_pose[3:]).as_matrix()
    ankle_b = (ankle_targets(robot, targets, leg_index) - base_pose[:3]) @ r_b  # R_b^T (a - p)
    ankle_l = ankle_in_hip_frame(robot, leg_index, ankle_b)
    psi = np.arctan2(ankle_l[:, 1], ankle_l[:, 0]) + np.where(psi_flip, np.pi, 0.0)
    psi = wrap_near(psi, q_ref[:, 0])
    th1, th2, c2 = knee_angles(ankle_l, psi, leg_geometry_table(robot)[leg_index], knee_sign)
    r_bh = r_b[None] @ robot.placement_rot[leg_index, 0]
    best, best_d = None, None
    for fl in (ankle_flip, -ankle_flip):
        kr, ap = wrist_angles(r_bh, psi, th1 + th2, fl, q_ref[:, 3])
        cand = np.stack([psi, th1, th2, kr, ap, q_ref[:, 5]], axis=1)
        cand[:, 1:5] = wrap_near(cand[:, 1:5], q_ref[:, 1:5])
        dist = np.linalg.norm(cand[:, 3:5] - q_ref[:, 3:5], axis=1)
        if best is None or best_d is None:
            best, best_d = cand, dist
        else:
            best = np.where((dist < best_d)[:, None], cand, best)
    assert best is not None
    return best, c2


def find_branch(robot: Robot, base_pose: np.ndarray, targets: np.ndarray, leg_index: np.ndarray,
                q_ref: np.ndarray) -> Branch | NumericBranch:
    """The branch (of 8) whose solution is nearest ``q_ref`` (K, 6) at ``base_pose`` (7,), for
    contact targets (K, 3) {W} of the 0-based legs ``leg_index`` (K,). Legs without the
    closed form: the DLS solution nearest ``q_ref`` (K, n)
    (:func:`pipeline.robot.ik_numeric_rates.numeric_find_branch`)."""
    if not has_closed_form(robot):
        return numeric_find_branch(robot, base_pose, targets, leg_index, q_ref)
    k_count = len(leg_index)
    best = np.full(k_count, np.inf)
    out = [np.zeros(k_count, bool), np.ones(k_count), np.ones(k_count)]
    for pf in (False, True):
        for ks in (1.0, -1.0):
            for af in (1.0, -1.0):
                q, _ = _on_branch(robot, base_pose, targets, leg_index, q_ref,
                                  np.full(k_count, pf), np.full(k_count, ks),
                                  np.full(k_count, af))
                dist = np.linalg.norm(q - q_ref, axis=1)
                better = dist < best
                best = np.where(better, dist, best)
                out[0] = np.where(better, pf, out[0])
                out[1] = np.where(better, ks, out[1])
                out[2] = np.where(better, af, out[2])
    return Branch(psi_flip=out[0].astype(bool), knee_sign=out[1], ankle_flip=out[2])


def branch_ik(robot: Robot, base_pose: np.ndarray, targets: np.ndarray, leg_index: np.ndarray,
              q_ref: np.ndarray, branch: Branch | NumericBranch
              ) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (K, 6) rad (unclipped: joint-limit and reach constraints stay continuous
    in the body pose) and reach measure c2 (K,) on a fixed branch. A NumericBranch gives the
    angles (K, n) and the reach measure 1 - sigma_min/sigma_max of the foot Jacobian
    (:func:`pipeline.robot.ik_numeric_rates.numeric_branch_ik`); both measures are <= 0.98
    (1 - REACH_MARGIN of the sway optimiser) in a comfortable stance and 1 at full stretch."""
    if isinstance(branch, NumericBranch):
        return numeric_branch_ik(robot, base_pose, targets, leg_index, q_ref, branch)
    return _on_branch(robot, base_pose, targets, leg_index, q_ref, branch.psi_flip,
                      branch.knee_sign, branch.ankle_flip)
