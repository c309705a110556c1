"""Leg chains out of a Pinocchio model: the URDF side of loading a robot.

In: a URDF path and the checked robot file (:class:`~pipeline.robot.robotfile.RobotFileSpec`).
Out: the Pinocchio model with every joint that is on no leg locked at its ``[fixed]`` angle
(:func:`build_model`), and per leg a :class:`LegChain` (:func:`read_legs`): its joints proximal
to distal with their placements, axes, masses and centres of mass, and its foot frame.

Checks (each a :class:`~pipeline.errors.RobotModelError` naming the file and the item): the
URDF parses; every named joint and frame exists; ``[fixed]`` names joints on no leg, within
their limits; each leg is one serial chain of revolute joints from the base link ending in
its foot frame; L >= 4 legs of one joint count n in 2..7; every leg joint has position limits
and a positive effort limit.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np
import pinocchio as pin

from pipeline.errors import RobotModelError
from pipeline.robot.robotfile import RobotFileSpec

MIN_LEGS = 4
JOINTS_PER_LEG_RANGE = (2, 7)
GRAVITY_WORLD_M_S2 = np.array([0.0, 0.0, -9.81])
"""Gravity in {W} (m/s^2), z up. The Pinocchio model is given the same vector."""

_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
         "JointModelRZ": (0.0, 0.0, 1.0)}


@dataclass
class LegChain:
    """One leg read from the model: its name, joints (proximal to distal), foot frame, and per
    joint the placement rotation (3, 3) and translation (3,) m in its parent, axis (3,),
    link mass kg and CoM (3,) m; the foot frame's position (3,) m in the last joint."""

    name: str
    joints: list[str]
    foot_frame: str
    rot: list[np.ndarray] = field(default_factory=list)
    pos: list[np.ndarray] = field(default_factory=list)
    axes: list[np.ndarray] = field(default_factory=list)
    masses: list[float] = field(default_factory=list)
    coms: list[np.ndarray] = field(default_factory=list)
    foot_pos: np.ndarray | None = None


def _check_urdf_limits(urdf: Path) -> None:
    """Name the joints whose ``<limit>`` lacks ``effort``: the URDF parser only says the file is
    invalid (and prints to the process's stderr), so they are found in the XML first."""
    try:
        root = ElementTree.parse(urdf).getroot()
    except ElementTree.ParseError as err:
        raise RobotModelError(f"URDF {urdf} is not valid XML: {err}") from err
    bad = [str(joint.get("name")) for joint in root.iter("joint")
           if joint.get("type") in ("revolute", "prismatic")
           and (limit := joint.find("limit")) is not None and limit.get("effort") is None]
    if bad:
        raise RobotModelError(f"joints {bad} of URDF {urdf} have a <limit> without effort; give "
                              "each leg joint <limit effort=...> (N m)")


@contextmanager
def _stderr_captured() -> Iterator[list[str]]:
    """Capture what C++ code writes to file descriptor 2 (urdfdom's parse errors), so a bad URDF
    gives one line, not several, on the process's stderr."""
    lines: list[str] = []
    with tempfile.TemporaryFile(mode="w+b") as sink:
        saved = os.dup(2)
        try:
            os.dup2(sink.fileno(), 2)
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            lines += [ln for ln in sink.read().decode(errors="replace").splitlines() if ln]


def _parse_urdf(urdf: Path) -> Any:
    if not urdf.is_file():
        raise RobotModelError(f"URDF {urdf} does not exist; pass the path of the robot's URDF")
    _check_urdf_limits(urdf)
    with _stderr_captured() as said:
        try:
            model: Any = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
            err_text = ""
        except (RuntimeError, ValueError) as err:
            err_text = str(err)
            model = None
    if model is None:
        detail = "; ".join(said[:3]) or err_text
        raise RobotModelError(f"Pinocchio could not parse URDF {urdf}: {detail}")
    return model


def _leg_joint_names(spec: RobotFileSpec) -> dict[str, str]:
    """Every leg joint named by the robot file -> the name of its leg."""
    names: dict[str, str] = {}
    for k, leg in enumerate(spec.legs):
        joints = leg.get("joints", [])
        lname = str(leg.get("name", f"leg{k + 1}"))
        if not isinstance(joints, list) or not all(isinstance(j, str) for j in joints):
            raise RobotModelError(f"joints of leg {lname!r} in robot file {spec.path} must be "
                                  "a list of joint names")
        for j in joints:
            if j in names:
                raise RobotModelError(f"joint {j!r} is on legs {names[j]!r} and {lname!r} in "
                                      f"robot file {spec.path}; a joint is on one leg")
            names[j] = lname
    return names


def _locked_configuration(model: Any, spec: RobotFileSpec, urdf: Path,
                          leg_joints: set[str]) -> tuple[list[int], np.ndarray, dict[str, float]]:
    """Joint ids to lock, the full configuration (nq,) holding them, and name -> value."""
    for name in spec.fixed_rad:
        if not model.existJointName(name):
            raise RobotModelError(f"[fixed] joint {name!r} of robot file {spec.path} is not in "
                                  f"URDF {urdf}")
        if name in leg_joints:
            raise RobotModelError(f"[fixed] joint {name!r} of robot file {spec.path} is on a "
                                  "leg; a leg joint cannot be held fixed")
    q_full = pin.neutral(model)
    lock_ids: list[int] = []
    fixed: dict[str, float] = {}
    for jid in range(2, model.njoints):
        name = model.names[jid]
        if name in leg_joints:
            continue
        value = spec.fixed_rad.get(name, 0.0)
        idx, nq = model.idx_qs[jid], model.nqs[jid]
        if nq == 1:
            lo, hi = model.lowerPositionLimit[idx], model.upperPositionLimit[idx]
            if np.isfinite(lo) and np.isfinite(hi) and lo < hi and not lo <= value <= hi:
                held = (f"[fixed] {name} = {value:g}" if name in spec.fixed_rad else
                        f"joint {name!r} is on no leg, so held at 0 (not in [fixed]), which")
                raise RobotModelError(
                    f"{held} is outside its URDF limits [{lo:g}, {hi:g}] (robot file "
                    f"{spec.path}); give it an angle inside them in [fixed], or put it on a leg"
                )
            q_full[idx] = value
        elif nq == 2:  # continuous joint: (cos, sin)
            q_full[idx], q_full[idx + 1] = np.cos(value), np.sin(value)
        else:
            raise RobotModelError(f"joint {name!r} of URDF {urdf} is on no leg and has {nq} "
                                  "coordinates; only 1-DOF joints can be held by [fixed]")
        lock_ids.append(jid)
        fixed[name] = float(value)
    return lock_ids, q_full, fixed


def _check_leg_count(spec: RobotFileSpec) -> None:
    if len(spec.legs) < MIN_LEGS:
        raise RobotModelError(
            f"robot file {spec.path} must list at least {MIN_LEGS} [[legs]] tables (a robot "
            f"needs four legs to stand while one steps), found {len(spec.legs)}"
        )


def build_model(urdf: Path, spec: RobotFileSpec) -> tuple[Any, dict[str, float]]:
    """The Pinocchio model of ``urdf`` on a free-flyer root, gravity along -z of {W}, with the
    joints on no leg locked (module docstring); and the locked joints' angles, rad."""
    full = _parse_urdf(urdf)
    _check_leg_count(spec)
    leg_joints = _leg_joint_names(spec)
    for name, leg in leg_joints.items():
        if not full.existJointName(name):
            raise RobotModelError(f"joint {name!r} of leg {leg!r} is not in URDF {urdf} "
                                  f"(robot file {spec.path})")
    lock_ids, q_full, fixed = _locked_configuration(full, spec, urdf, set(leg_joints))
    model = pin.buildReducedModel(full, lock_ids, q_full) if lock_ids else full
    model.gravity.linear = GRAVITY_WORLD_M_S2.copy()
    return model, fixed


def _joint_axis(model: Any, jid: int, jname: str, urdf: Path) -> np.ndarray:
    short = model.joints[jid].shortname()
    if short in _AXES:
        return np.array(_AXES[short])
    if short == "JointModelRevoluteUnaligned":
        return np.asarray(model.joints[jid].extract().axis, dtype=float).copy()
    if short.startswith("JointModelRUB"):
        raise RobotModelError(f"joint {jname!r} in {urdf} is continuous (no position limits); "
                              "give the URDF joint type revolute with <limit lower upper>")
    raise RobotModelError(
        f"joint {jname!r} in {urdf} is of type {short}; swaylab legs need revolute joints"
    )


def _read_leg(model: Any, leg: dict[str, Any], k: int, urdf: Path, cfg_path: Path) -> LegChain:
    """Leg ``k`` (0-based) of the robot file: its joints must form one serial chain from the
    base link, ending in the foot frame (RobotModelError naming what is wrong)."""
    chain = LegChain(name=str(leg.get("name", f"leg{k + 1}")),
                     joints=[str(j) for j in leg.get("joints", [])],
                     foot_frame=str(leg.get("foot_frame", "")))
    lname = chain.name
    if not chain.joints:
        raise RobotModelError(f"leg {lname!r} in {cfg_path} names no joints")
    parent = 1  # the free-flyer root joint carries the base link
    for jname in chain.joints:
        if not model.existJointName(jname):
            raise RobotModelError(f"joint {jname!r} of leg {lname!r} is not in URDF {urdf}")
        jid = model.getJointId(jname)
        if model.parents[jid] != parent:
            raise RobotModelError(
                f"joint {jname!r} of leg {lname!r} does not follow "
                f"{model.names[parent]!r} in {urdf}; the leg is not one serial chain: list "
                f"each leg's joints proximal to distal from the base link (robot file {cfg_path})"
            )
        m_j = model.jointPlacements[jid]
        chain.rot.append(np.array(m_j.rotation))
        chain.pos.append(np.array(m_j.translation))
        chain.axes.append(_joint_axis(model, jid, jname, urdf))
        chain.masses.append(float(model.inertias[jid].mass))
        chain.coms.append(np.array(model.inertias[jid].lever))
        parent = jid
    foot = chain.foot_frame
    if not foot or not model.existFrame(foot):
        raise RobotModelError(f"foot frame {foot!r} of leg {lname!r} is not in URDF {urdf} "
                              f"(robot file {cfg_path})")
    frame = model.frames[model.getFrameId(foot)]
    if frame.parentJoint != parent:
        raise RobotModelError(
            f"foot frame {foot!r} of leg {lname!r} is not attached to its last joint "
            f"{model.names[parent]!r} in {urdf} (robot file {cfg_path})"
        )
    chain.foot_pos = np.array(frame.placement.translation)
    return chain


def read_legs(model: Any, spec: RobotFileSpec, urdf: Path) -> list[LegChain]:
    """Every leg of the robot file, L >= 4 of one joint count n in 2..7."""
    cfg_path = spec.path
    _check_leg_count(spec)
    legs: list[LegChain] = []
    for k, leg in enumerate(spec.legs):
        chain = _read_leg(model, leg, k, urdf, cfg_path)
        if legs and len(chain.joints) != len(legs[0].joints):
            raise RobotModelError(
                f"leg {chain.name!r} in {cfg_path} has {len(chain.joints)} joints, the first "
                f"leg {len(legs[0].joints)}; all legs must have the same number of joints"
            )
        legs.append(chain)
    lo, hi = JOINTS_PER_LEG_RANGE
    if not lo <= len(legs[0].joints) <= hi:
        raise RobotModelError(f"legs in {cfg_path} have {len(legs[0].joints)} joints; swaylab "
                              f"takes {lo} to {hi} joints per leg")
    names = [leg.name for leg in legs]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise RobotModelError(f"leg names {twice} appear twice in robot file {cfg_path}")
    return legs


def joint_limits(model: Any, joint_names: list[str], urdf: Path
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(J,) lower and upper position limits, rad, and effort limits, N m, of the joints."""
    jids = [model.getJointId(n) for n in joint_names]
    q_min = np.array([model.lowerPositionLimit[model.idx_qs[j]] for j in jids])
    q_max = np.array([model.upperPositionLimit[model.idx_qs[j]] for j in jids])
    tau_max = np.array([model.effortLimit[model.idx_vs[j]] for j in jids])
    if np.any(tau_max <= 0) or not np.all(np.isfinite(tau_max)):
        bad = [joint_names[i] for i in np.flatnonzero(~(tau_max > 0) | ~np.isfinite(tau_max))]
        raise RobotModelError(f"joints {bad} of {urdf} have no positive effort limit; give "
                              "each leg joint <limit effort=...> (N m) in the URDF")
    bad = [joint_names[i] for i in np.flatnonzero(~(q_min < q_max) | ~np.isfinite(q_min)
                                                  | ~np.isfinite(q_max))]
    if bad:
        raise RobotModelError(f"joints {bad} of {urdf} have no position limits; give each leg "
                              "joint <limit lower=... upper=...> (rad) in the URDF")
    return q_min, q_max, tau_max
