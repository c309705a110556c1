"""The immutable robot model, loaded from a URDF with Pinocchio plus a small leg config.

In: a URDF path and a leg config (TOML: ``[robot]`` with ``base_link``, ``wheel_radius_m``,
``payload_kg``; one ``[[legs]]`` table per leg with ``name``, ``joints`` proximal to distal
and ``foot_frame``). Out: a frozen :class:`Robot` holding the Pinocchio model (treated as
read-only; scratch ``pin.Data`` is made by the callers that need it) and the flat arrays the
batched kernels of :mod:`pipeline.robot.kinematics` use.

Every leg must be a serial chain of revolute joints hanging from the base link, and all legs
must have the same number of joints (the kernels batch over legs).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from pipeline.errors import RobotModelError

_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
         "JointModelRZ": (0.0, 0.0, 1.0)}

GRAVITY_WORLD_M_S2 = np.array([0.0, 0.0, -9.81])
"""Gravity in {W} (m/s^2), z up. The Pinocchio model is given the same vector."""


@dataclass(frozen=True, eq=False)
class Robot:
    """A legged robot: names, limits and the constant chain data of every leg.

    Shapes use L = number of legs, n = joints per leg, J = L * n (leg-major joint order).

    Attributes
    ----------
    name : robot name.
    joint_names : (J,) joint names, leg-major (leg 1's joints proximal to distal, then leg 2...).
    leg_names : (L,) leg names from the config.
    foot_frames : (L,) URDF frame names of each foot (wheel centre for ATHLETE).
    q_min_rad, q_max_rad : (J,) joint limits, rad.
    tau_max_nm : (J,) joint torque limits (URDF ``effort``), N m.
    wheel_radius_m : tire radius; the contact point is the foot frame minus this along world z.
    payload_kg : mass added at the chassis (at ``payload_com_base_m`` in {R}).
    placement_rot : (L, n, 3, 3) rotation of each joint frame in its parent joint's frame
        (the first joint of a leg: in the base frame {R}).
    placement_pos_m : (L, n, 3) origin of each joint frame in its parent's frame, m.
    axis : (L, n, 3) unit rotation axis of each joint in its own frame.
    link_mass_kg : (L, n) mass moved by each joint's own body (its child links welded together).
    link_com_m : (L, n, 3) centre of mass of that body in the joint frame, m.
    foot_pos_m : (L, 3) foot frame origin in the last joint's frame, m.
    base_mass_kg : chassis mass (without payload), kg. base_com_m : (3,) its CoM in {R}.
    model : the Pinocchio model (free-flyer root), read-only by convention.
    """

    name: str
    joint_names: tuple[str, ...]
    leg_names: tuple[str, ...]
    foot_frames: tuple[str, ...]
    q_min_rad: np.ndarray
    q_max_rad: np.ndarray
    tau_max_nm: np.ndarray
    wheel_radius_m: float
    placement_rot: np.ndarray
    placement_pos_m: np.ndarray
    axis: np.ndarray
    link_mass_kg: np.ndarray
    link_com_m: np.ndarray
    foot_pos_m: np.ndarray
    base_mass_kg: float
    base_com_m: np.ndarray
    model: Any = field(repr=False)
    urdf_path: Path | None = None
    payload_kg: float = 0.0
    payload_com_base_m: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def n_legs(self) -> int:
        """Number of legs L."""
        return len(self.leg_names)

    @property
    def joints_per_leg(self) -> int:
        """Joints per leg n."""
        return int(self.axis.shape[1])

    @property
    def n_joints(self) -> int:
        """Total joints J = L * n."""
        return len(self.joint_names)

    @property
    def leg_of_joint(self) -> np.ndarray:
        """(J,) 0-based leg index of every joint."""
        return np.repeat(np.arange(self.n_legs), self.joints_per_leg)

    def leg_slice(self, leg: int) -> slice:
        """Columns of the joint vector that belong to 1-based leg ``leg``."""
        if not 1 <= leg <= self.n_legs:
            raise RobotModelError(
                f"leg {leg} does not exist: {self.name} has legs 1..{self.n_legs}"
            )
        n = self.joints_per_leg
        return slice((leg - 1) * n, leg * n)

    @property
    def legs_mass_kg(self) -> float:
        """Mass of all legs together, kg."""
        return float(self.link_mass_kg.sum())

    @property
    def total_mass_kg(self) -> float:
        """Robot plus payload, kg."""
        return self.base_mass_kg + self.legs_mass_kg + self.payload_kg

    @property
    def weight_n(self) -> float:
        """Total weight (robot plus payload), N."""
        return self.total_mass_kg * float(-GRAVITY_WORLD_M_S2[2])

    def with_payload(self, payload_kg: float, com_base_m: np.ndarray | None = None) -> Robot:
        """A copy carrying ``payload_kg`` at ``com_base_m`` in {R} (default: the chassis CoM)."""
        if not np.isfinite(payload_kg) or payload_kg < 0:
            raise RobotModelError(f"payload must be a finite mass >= 0 kg, got {payload_kg!r}")
        com = self.base_com_m.copy() if com_base_m is None else np.asarray(com_base_m, float)
        if com.shape != (3,) or not np.all(np.isfinite(com)):
            raise RobotModelError("payload centre of mass must be 3 finite numbers in {R}, m")
        return replace(self, payload_kg=float(payload_kg), payload_com_base_m=com)


def _read_config(path: Path) -> dict[str, Any]:
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except OSError as err:
        raise RobotModelError(f"cannot read robot config {path}: {err.strerror}") from err
    except tomllib.TOMLDecodeError as err:
        raise RobotModelError(f"robot config {path} is not valid TOML: {err}") from err


def _joint_axis(model: Any, jid: int, jname: str, urdf: Path) -> np.ndarray:
    jmodel = model.joints[jid]
    short = jmodel.shortname()
    if short in _AXES:
        return np.array(_AXES[short])
    if short == "JointModelRevoluteUnaligned":
        return np.asarray(jmodel.extract().axis, dtype=float).copy()
    raise RobotModelError(
        f"joint {jname!r} in {urdf} is of type {short}; swaylab legs need revolute joints"
    )


@dataclass
class _LegChain:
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


def _build_model(urdf: Path) -> Any:
    """The Pinocchio model of ``urdf`` on a free-flyer root, gravity along -z of {W}."""
    if not urdf.is_file():
        raise RobotModelError(f"URDF {urdf} does not exist; pass the path of the robot's URDF")
    try:
        model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    except (RuntimeError, ValueError) as err:
        raise RobotModelError(f"Pinocchio could not parse URDF {urdf}: {err}") from err
    model.gravity.linear = GRAVITY_WORLD_M_S2.copy()
    return model


def _read_leg(model: Any, leg: dict[str, Any], k: int, urdf: Path, cfg_path: Path) -> _LegChain:
    """Leg ``k`` (0-based) of the config: its joints must form one serial chain from the base
    link, ending in the foot frame (RobotModelError naming what is wrong)."""
    chain = _LegChain(name=str(leg.get("name", f"leg{k + 1}")),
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
                f"{model.names[parent]!r} in {urdf}; list each leg's joints proximal to "
                "distal as one serial chain from the base"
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
        raise RobotModelError(f"foot frame {foot!r} of leg {lname!r} is not in URDF {urdf}")
    frame = model.frames[model.getFrameId(foot)]
    if frame.parentJoint != parent:
        raise RobotModelError(
            f"foot frame {foot!r} of leg {lname!r} is not attached to its last joint "
            f"{model.names[parent]!r} in {urdf}"
        )
    chain.foot_pos = np.array(frame.placement.translation)
    return chain


def _read_legs(model: Any, cfg: dict[str, Any], urdf: Path, cfg_path: Path) -> list[_LegChain]:
    """Every leg of the config, of one joint count, claiming every joint of the URDF."""
    legs_cfg = cfg.get("legs", [])
    if not isinstance(legs_cfg, list) or len(legs_cfg) < 3:
        raise RobotModelError(
            f"robot config {cfg_path} must list at least three [[legs]] tables, found "
            f"{len(legs_cfg) if isinstance(legs_cfg, list) else 0}"
        )
    legs: list[_LegChain] = []
    for k, leg in enumerate(legs_cfg):
        chain = _read_leg(model, leg, k, urdf, cfg_path)
        if legs and len(chain.joints) != len(legs[0].joints):
            raise RobotModelError(
                f"leg {chain.name!r} in {cfg_path} has {len(chain.joints)} joints, the first "
                f"leg {len(legs[0].joints)}; all legs must have the same number of joints"
            )
        legs.append(chain)
    claimed = {j for leg in legs for j in leg.joints}
    extra = [model.names[j] for j in range(2, model.njoints) if model.names[j] not in claimed]
    if extra:
        raise RobotModelError(
            f"joints {extra} of {urdf} belong to no leg in {cfg_path}; "
            "list them in a [[legs]] table"
        )
    return legs


def _joint_limits(model: Any, joint_names: list[str], urdf: Path
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(J,) lower and upper position limits, rad, and effort limits, N m, of the joints."""
    jids = [model.getJointId(n) for n in joint_names]
    q_min = np.array([model.lowerPositionLimit[model.idx_qs[j]] for j in jids])
    q_max = np.array([model.upperPositionLimit[model.idx_qs[j]] for j in jids])
    tau_max = np.array([model.effortLimit[model.idx_vs[j]] for j in jids])
    if np.any(tau_max <= 0) or not np.all(np.isfinite(tau_max)):
        bad = [joint_names[i] for i in np.flatnonzero(~(tau_max > 0))]
        raise RobotModelError(f"joints {bad} of {urdf} have no positive effort limit")
    return q_min, q_max, tau_max


def load_robot(urdf_path: str | Path, config_path: str | Path) -> Robot:
    """Load a legged robot from its URDF and leg config (see the module docstring).

    Raises :class:`RobotModelError` naming the missing leg, joint or frame.
    """
    urdf = Path(urdf_path)
    cfg_path = Path(config_path)
    cfg = _read_config(cfg_path)
    model = _build_model(urdf)
    robot_cfg = cfg.get("robot", {})
    base_link = str(robot_cfg.get("base_link", ""))
    if base_link and not model.existFrame(base_link):
        raise RobotModelError(f"base_link {base_link!r} of {cfg_path} is not a link of {urdf}")
    legs = _read_legs(model, cfg, urdf, cfg_path)
    joint_names = [j for leg in legs for j in leg.joints]
    q_min, q_max, tau_max = _joint_limits(model, joint_names, urdf)
    wheel = float(robot_cfg.get("wheel_radius_m", 0.0))
    if not np.isfinite(wheel) or wheel < 0:
        raise RobotModelError(f"wheel_radius_m in {cfg_path} must be >= 0 m, got {wheel}")
    base_inertia = model.inertias[1]
    shape = (len(legs), len(legs[0].joints))

    def stacked(attr: str, *tail: int) -> np.ndarray:
        return np.array([x for leg in legs for x in getattr(leg, attr)]).reshape(*shape, *tail)

    return Robot(
        name=str(robot_cfg.get("name", model.name)),
        joint_names=tuple(joint_names),
        leg_names=tuple(leg.name for leg in legs),
        foot_frames=tuple(leg.foot_frame for leg in legs),
        q_min_rad=q_min,
        q_max_rad=q_max,
        tau_max_nm=tau_max,
        wheel_radius_m=wheel,
        placement_rot=stacked("rot", 3, 3),
        placement_pos_m=stacked("pos", 3),
        axis=stacked("axes", 3),
        link_mass_kg=stacked("masses"),
        link_com_m=stacked("coms", 3),
        foot_pos_m=np.array([leg.foot_pos for leg in legs]),
        base_mass_kg=float(base_inertia.mass),
        base_com_m=np.array(base_inertia.lever),
        model=model,
        urdf_path=urdf,
        payload_kg=float(robot_cfg.get("payload_kg", 0.0)),
    )


def default_robot(payload_kg: float = 0.0) -> Robot:
    """The built-in ATHLETE model (895 kg, six 6-joint legs), optionally with a payload."""
    data = resources.files("pipeline.robot") / "data"
    with resources.as_file(data / "athlete.urdf") as urdf, resources.as_file(
        data / "athlete.toml"
    ) as cfg:
        robot = load_robot(urdf, cfg)
    return robot.with_payload(payload_kg) if payload_kg else robot
