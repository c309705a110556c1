"""The immutable robot model, loaded from a URDF with Pinocchio and a robot file.

In: a robot file (:mod:`pipeline.robot.robotfile`: ``[robot]``, ``[[legs]]``, ``[stand]``,
``[fixed]``, ``[log_names]``, ``[defaults]``) whose ``[robot] urdf`` names the URDF
(:func:`load_robot_file`), or a URDF path and such a file (:func:`load_robot`).
Out: a frozen :class:`Robot` holding the Pinocchio model (treated as read-only; scratch
``pin.Data`` is made by the callers that need it) and the flat arrays the batched kernels of
:mod:`pipeline.robot.kinematics` use.

A robot has L >= 4 legs (fewer cannot stand while one steps). Every leg is a serial chain of
n = 2..7 revolute joints with position and effort limits hanging from the base link, and all
legs have the same n (the kernels batch over legs). URDF joints on no leg (an arm, a head, a
spinning lidar) are locked at their ``[fixed]`` angle (0 when not listed) with Pinocchio's
``buildReducedModel``: their links are welded to the link they hang from, so their mass and
centre of mass count, and :attr:`Robot.model` holds only the leg joints.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import RobotModelError
from pipeline.robot.chains import GRAVITY_WORLD_M_S2, build_model, joint_limits, read_legs
from pipeline.robot.robotfile import RobotFileSpec, read_robot_file

__all__ = ["GRAVITY_WORLD_M_S2", "Robot", "default_robot", "load_robot", "load_robot_file"]

STAND_LIMIT_TOL_RAD = 1e-9
"""A ``[stand]`` angle may sit on its limit to this tolerance (rounding in the file)."""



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
    model : the Pinocchio model (free-flyer root), read-only by convention; joints on no leg
        are locked (module docstring), so its joints are exactly ``joint_names``.
    stand_q_rad : (J,) the robot file's ``[stand]`` pose, rad (joints not named: 0).
    base_link, imu_link : URDF link names of the chassis {R} and of the link the IMU is on.
    fixed_q_rad : URDF joints on no leg and the angle (rad) they are held at.
    log_names : joint name in the logs -> URDF joint name, where they differ (``[log_names]``).
    default_k_zz_n_m : ``[defaults] k_zz`` (N/m), or None. default_rig_path : ``[defaults] rig``.
    robot_file : the robot file the model came from. is_default : the shipped ATHLETE.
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
    stand_q_rad: np.ndarray = field(default_factory=lambda: np.zeros(0))
    base_link: str = ""
    imu_link: str = ""
    fixed_q_rad: dict[str, float] = field(default_factory=dict)
    log_names: dict[str, str] = field(default_factory=dict)
    default_k_zz_n_m: float | None = None
    default_rig_path: Path | None = None
    robot_file: Path | None = None
    is_default: bool = False

    @property
    def foot_radius_m(self) -> float:
        """Radius of the wheel or sphere foot, m (the contact is this far below the foot frame
        along world z); an alias of ``wheel_radius_m``."""
        return self.wheel_radius_m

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




def _stand_angles(spec: RobotFileSpec, joint_names: list[str], q_min: np.ndarray,
                  q_max: np.ndarray) -> np.ndarray:
    """(J,) the ``[stand]`` angles, rad, checked: leg joints only, inside the limits."""
    index = {name: i for i, name in enumerate(joint_names)}
    stand = np.zeros(len(joint_names))
    for name, value in spec.stand_rad.items():
        if name not in index:
            raise RobotModelError(f"[stand] joint {name!r} of robot file {spec.path} is on no "
                                  "leg; name leg joints only")
        stand[index[name]] = value
    outside = np.flatnonzero((stand < q_min - STAND_LIMIT_TOL_RAD)
                             | (stand > q_max + STAND_LIMIT_TOL_RAD))
    if outside.size:
        i = int(outside[0])
        raise RobotModelError(
            f"[stand] {joint_names[i]} = {np.degrees(stand[i]):.1f} deg of robot file "
            f"{spec.path} is outside its limits [{np.degrees(q_min[i]):.1f}, "
            f"{np.degrees(q_max[i]):.1f}] deg"
            + (f" (and {outside.size - 1} more joints)" if outside.size > 1 else "")
        )
    return stand


def _check_links(model: Any, spec: RobotFileSpec, urdf: Path) -> tuple[str, str]:
    """The base and IMU link names, checked: both are links of the URDF fixed to its root link
    (the base its root itself as far as the model tells: welded to the free flyer)."""
    base_link = spec.base_link
    imu_link = spec.imu_link or base_link
    for key, name, moving in (
            ("base_link", base_link, f"is not the root link of URDF {urdf}; name the chassis "
                                     "link"),
            ("imu_link", imu_link, "moves with a leg joint; name a link fixed to the chassis")):
        if not name:
            continue
        if not model.existFrame(name):
            raise RobotModelError(f"{key} {name!r} of robot file {spec.path} is not a link of "
                                  f"URDF {urdf}")
        if model.frames[model.getFrameId(name)].parentJoint != 1:
            raise RobotModelError(f"{key} {name!r} of robot file {spec.path} {moving}")
    return base_link, imu_link


def _load(urdf: Path, spec: RobotFileSpec) -> Robot:
    model, fixed = build_model(urdf, spec)
    base_link, imu_link = _check_links(model, spec, urdf)
    legs = read_legs(model, spec, urdf)
    joint_names = [j for leg in legs for j in leg.joints]
    q_min, q_max, tau_max = joint_limits(model, joint_names, urdf)
    unknown = sorted(set(spec.log_names.values()) - set(joint_names))
    if unknown:
        raise RobotModelError(f"[log_names] of robot file {spec.path} maps to {unknown}, which "
                              "are not leg joints")
    base_inertia = model.inertias[1]
    shape = (len(legs), len(legs[0].joints))

    def stacked(attr: str, *tail: int) -> np.ndarray:
        return np.array([x for leg in legs for x in getattr(leg, attr)]).reshape(*shape, *tail)

    return Robot(
        name=spec.name or str(model.name),
        joint_names=tuple(joint_names),
        leg_names=tuple(leg.name for leg in legs),
        foot_frames=tuple(leg.foot_frame for leg in legs),
        q_min_rad=q_min,
        q_max_rad=q_max,
        tau_max_nm=tau_max,
        wheel_radius_m=spec.foot_radius_m,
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
        payload_kg=spec.payload_kg,
        stand_q_rad=_stand_angles(spec, joint_names, q_min, q_max),
        base_link=base_link,
        imu_link=imu_link,
        fixed_q_rad=fixed,
        log_names=dict(spec.log_names),
        default_k_zz_n_m=spec.default_k_zz_n_m,
        default_rig_path=spec.default_rig,
        robot_file=spec.path,
    )


def load_robot_file(path: str | Path) -> Robot:
    """Load a robot from its robot file, whose ``[robot] urdf`` names the URDF (relative to
    the file). Raises :class:`RobotModelError` naming the file and the item."""
    spec = read_robot_file(path)
    if spec.urdf is None:
        raise RobotModelError(f"robot file {spec.path} has no [robot] urdf; name the URDF file "
                              "(relative to the robot file)")
    return _load(spec.urdf, spec)


def load_robot(urdf_path: str | Path, config_path: str | Path) -> Robot:
    """Load a robot from a URDF and a robot file (whose ``[robot] urdf`` is then ignored).

    Raises :class:`RobotModelError` naming the missing leg, joint or frame.
    """
    return _load(Path(urdf_path), read_robot_file(config_path))


def default_robot_file() -> Path:
    """Path of the shipped ATHLETE robot file (the installed package's data)."""
    return Path(str(resources.files("pipeline.robot") / "data" / "athlete.toml"))


def default_robot(payload_kg: float = 0.0) -> Robot:
    """The built-in ATHLETE model (895 kg, six 6-joint legs), optionally with a payload."""
    robot = replace(load_robot_file(default_robot_file()), is_default=True)
    return robot.with_payload(payload_kg) if payload_kg else robot
