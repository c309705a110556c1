"""The shipped quadruped: a 68 kg research quadruped, written as a URDF from constants here.

In: nothing (the design is the constants of this module: a generic electric research
quadruped in the 50-90 kg class, of ANYmal C / HyQ size, with 3-joint legs and point feet).
Out: the URDF text (:func:`quadruped_urdf`) and the robot file (:func:`quadruped_robot_toml`,
the "Robot file" format of the README) that ship as ``data/quadruped.urdf`` and
``data/quadruped.toml``; ``tests/robot/test_quadruped_files.py`` checks that the shipped files
equal this output, and :func:`quadruped_robot_file` locates the shipped robot file.

Design. Trunk: a 0.80 x 0.34 x 0.20 m box of 36 kg, its centre the base frame {R} (x forward,
y left, z up). Legs in the order LF, RF, LH, RH, each hip-abduction/adduction (HAA, about x)
at (+-0.36, +-0.12, 0) m in {R}, hip flexion/extension (HFE, about y) 0.10 m further out
sideways, knee flexion/extension (KFE, about y) 0.35 m below the HFE along the thigh, the foot
(a rubber sphere of radius 0.03 m, its centre the foot frame) 0.35 m below the knee along the
shank. With every joint at 0 a leg hangs straight down. The hind legs mirror the front ones
fore and aft (their HFE and KFE limits and stand angles negated): in the stand the front
knees point aft and the hind knees forward, so the legs' masses balance about the feet and the
whole-robot CoM lies over the feet's centroid. Link masses: hip
2.5 kg, thigh 4.0 kg (its actuator near the hip), shank 1.5 kg; 4 x 8 kg legs + 36 kg trunk =
68 kg. Inertias are those of solid boxes and cylinders of the stated sizes (so positive
definite and satisfying the triangle inequality). Effort limits 120 / 120 / 150 N m, speed
limits 8 rad/s: the class of quasi-direct-drive actuators of research quadrupeds of this size.

Stand. Front legs HFE = 0.8 rad, KFE = -1.6 rad = -2 HFE (hind legs -0.8, 1.6): with equal
thigh and shank the foot is exactly below its HFE axis, the base 2 x 0.35 cos(0.8) + 0.03 =
0.518 m above the ground, every foot on the ground plane.
All lengths in m, masses in kg, angles in rad, efforts in N m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from pipeline.errors import RobotModelError

NAME = "swaylab quadruped"
LEG_NAMES = ("LF", "RF", "LH", "RH")
"""Leg order of the robot file: left front, right front, left hind, right hind."""

TRUNK_SIZE_M = (0.80, 0.34, 0.20)
TRUNK_MASS_KG = 36.0
HAA_X_M = 0.36
HAA_Y_M = 0.12
HFE_Y_OFFSET_M = 0.10
THIGH_M = 0.35
SHANK_M = 0.35
FOOT_RADIUS_M = 0.03
IMU_XYZ_M = (0.10, 0.0, 0.06)
"""IMU link origin in {R}, axes parallel to {R}."""

STAND_HFE_RAD = 0.8
STAND_KFE_RAD = -1.6
K_ZZ_N_M = 5.0e4
"""Default vertical foot stiffness: a solid rubber hemisphere (radius 0.03 m, E ~ 3 MPa,
Poisson ~ 0.5) pressed on rigid ground by a quarter of the weight (167 N) compresses by
~3 mm (Hertz), a secant stiffness of ~5e4 N/m."""


@dataclass(frozen=True)
class LegJoint:
    """One joint of a leg and the link it moves.

    ``axis``: rotation axis in the joint frame. ``lower_rad``/``upper_rad``/``effort_nm``:
    URDF limits. ``origin_m``: joint origin in the parent's frame (y of the left legs; the
    right legs mirror it). ``child``: link name suffix; ``mass_kg``, ``com_m`` (left legs'
    y, mirrored for the right) and ``box_m`` (the solid box whose inertia the link has).
    """

    kind: str
    axis: tuple[float, float, float]
    lower_rad: float
    upper_rad: float
    effort_nm: float
    origin_m: tuple[float, float, float]
    child: str
    mass_kg: float
    com_m: tuple[float, float, float]
    box_m: tuple[float, float, float]


LEG: tuple[LegJoint, ...] = (
    LegJoint("HAA", (1, 0, 0), -0.70, 0.70, 120.0, (0.0, 0.0, 0.0),
             "hip", 2.5, (0.0, 0.05, 0.0), (0.12, 0.10, 0.10)),
    LegJoint("HFE", (0, 1, 0), -1.20, 2.00, 120.0, (0.0, HFE_Y_OFFSET_M, 0.0),
             "thigh", 4.0, (0.0, 0.0, -0.12), (0.07, 0.07, THIGH_M)),
    LegJoint("KFE", (0, 1, 0), -2.70, -0.10, 150.0, (0.0, 0.0, -THIGH_M),
             "shank", 1.5, (0.0, 0.0, -0.15), (0.04, 0.04, SHANK_M)),
)
"""The three joints of a front leg, proximal to distal (HAA about x, HFE and KFE about y)."""

VELOCITY_RAD_S = 8.0


def leg_limits_rad(leg: str, joint: LegJoint) -> tuple[float, float]:
    """(lower, upper) limits of ``joint`` on leg ``leg``: the hind legs' HFE and KFE are the
    front legs' mirrored fore and aft (negated)."""
    if leg[1] == "H" and joint.kind != "HAA":
        return -joint.upper_rad, -joint.lower_rad
    return joint.lower_rad, joint.upper_rad


def stand_q_rad(leg: str) -> tuple[float, float, float]:
    """Stand angles (HAA, HFE, KFE) of leg ``leg``, rad."""
    sign = -1.0 if leg[1] == "H" else 1.0
    return 0.0, sign * STAND_HFE_RAD, sign * STAND_KFE_RAD


def leg_hip_xy_m(leg: str) -> tuple[float, float]:
    """HAA origin (x, y) in {R} of leg ``leg`` (one of :data:`LEG_NAMES`), m."""
    sx = 1.0 if leg[1] == "F" else -1.0
    sy = 1.0 if leg[0] == "L" else -1.0
    return sx * HAA_X_M, sy * HAA_Y_M


def stand_height_m() -> float:
    """Height of {R} above flat ground in the stand pose, m."""
    return (THIGH_M * math.cos(STAND_HFE_RAD)
            + SHANK_M * math.cos(STAND_HFE_RAD + STAND_KFE_RAD) + FOOT_RADIUS_M)


def total_mass_kg() -> float:
    """Trunk plus four legs, kg."""
    return TRUNK_MASS_KG + len(LEG_NAMES) * sum(j.mass_kg for j in LEG)


def _box_inertia(mass: float, size: tuple[float, float, float]) -> tuple[float, float, float]:
    """Principal inertias (kg m^2) of a solid box of ``size`` (m) about its centre."""
    a, b, c = size
    return (mass * (b * b + c * c) / 12.0, mass * (a * a + c * c) / 12.0,
            mass * (a * a + b * b) / 12.0)


def _fmt(values: tuple[float, ...]) -> str:
    return " ".join(f"{v + 0.0:.12g}" for v in values)


def _link(name: str, mass: float, com: tuple[float, float, float],
          box: tuple[float, float, float]) -> str:
    ixx, iyy, izz = _box_inertia(mass, box)
    return (
        f'  <link name="{name}">\n'
        f'    <inertial>\n      <origin xyz="{_fmt(com)}" rpy="0 0 0"/>\n'
        f'      <mass value="{mass:.12g}"/>\n'
        f'      <inertia ixx="{ixx:.12g}" ixy="0" ixz="0" iyy="{iyy:.12g}" iyz="0" '
        f'izz="{izz:.12g}"/>\n    </inertial>\n  </link>\n'
    )


def _fixed(name: str, parent: str, child: str, xyz: tuple[float, float, float]) -> str:
    return (f'  <joint name="{name}" type="fixed">\n'
            f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
            f'    <origin xyz="{_fmt(xyz)}" rpy="0 0 0"/>\n  </joint>\n')


def quadruped_urdf() -> str:
    """The URDF of the shipped quadruped (12 revolute joints, 4 foot frames, an IMU link)."""
    parts = [
        '<?xml version="1.0"?>\n',
        "<!-- swaylab quadruped: a generic 68 kg research quadruped, generated by\n"
        "     pipeline.robot.quadruped from its documented constants. Do not edit by hand. -->\n",
        '<robot name="swaylab_quadruped">\n',
        _link("base", TRUNK_MASS_KG, (0.0, 0.0, 0.0), TRUNK_SIZE_M),
        '  <link name="imu_link"/>\n',
        _fixed("imu_joint", "base", "imu_link", IMU_XYZ_M),
    ]
    for leg in LEG_NAMES:
        sy = 1.0 if leg[0] == "L" else -1.0
        parent = "base"
        for k, joint in enumerate(LEG):
            if k == 0:
                xyz = (*leg_hip_xy_m(leg), 0.0)
            else:
                xyz = (joint.origin_m[0], sy * joint.origin_m[1], joint.origin_m[2])
            com = (joint.com_m[0], sy * joint.com_m[1], joint.com_m[2])
            child = f"{leg}_{joint.child}"
            lower, upper = leg_limits_rad(leg, joint)
            parts += [
                _link(child, joint.mass_kg, com, joint.box_m),
                f'  <joint name="{leg}_{joint.kind}" type="revolute">\n',
                f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n',
                f'    <origin xyz="{_fmt(xyz)}" rpy="0 0 0"/>\n',
                f'    <axis xyz="{_fmt(tuple(float(a) for a in joint.axis))}"/>\n',
                f'    <limit lower="{lower:.12g}" upper="{upper:.12g}" '
                f'effort="{joint.effort_nm:.12g}" velocity="{VELOCITY_RAD_S:.12g}"/>\n',
                "  </joint>\n",
            ]
            parent = child
        foot = f"{leg}_FOOT"
        parts += [
            f'  <link name="{foot}">\n    <collision>\n      <geometry><sphere '
            f'radius="{FOOT_RADIUS_M:.12g}"/></geometry>\n    </collision>\n  </link>\n',
            _fixed(f"{leg}_foot_joint", parent, foot, (0.0, 0.0, -SHANK_M)),
        ]
    parts.append("</robot>\n")
    return "".join(parts)


def quadruped_robot_toml() -> str:
    """The robot file of the shipped quadruped (legs, stand pose, default foot stiffness)."""
    lines = [
        "# Robot file of the shipped swaylab quadruped (generated by pipeline.robot.quadruped).",
        "[robot]",
        f'name = "{NAME}"',
        'urdf = "quadruped.urdf"',
        'base_link = "base"',
        f"foot_radius_m = {FOOT_RADIUS_M}",
        'imu_link = "imu_link"',
        "payload_kg = 0.0",
        "",
    ]
    for leg in LEG_NAMES:
        joints = ", ".join(f'"{leg}_{j.kind}"' for j in LEG)
        lines += ["[[legs]]", f'name = "{leg}"', f"joints = [{joints}]",
                  f'foot_frame = "{leg}_FOOT"', ""]
    lines.append("[stand]  # feet below the HFE axes, knees bent inwards, base "
                 f"{stand_height_m():.3f} m above the ground")
    for leg in LEG_NAMES:
        lines += [f"{leg}_{j.kind} = {angle}" for j, angle in zip(LEG, stand_q_rad(leg),
                                                                   strict=True)]
    lines += [
        "",
        "[defaults]",
        "# rubber sphere foot on rigid ground: Hertz secant stiffness at a quarter of the weight",
        f"k_zz = {K_ZZ_N_M:.1f}",
        "",
    ]
    return "\n".join(lines)


def quadruped_robot_file() -> Path:
    """Path of the shipped quadruped's robot file (``data/quadruped.toml`` of this package).

    Raises :class:`RobotModelError` when the package data is not on the file system (an
    install that keeps packages zipped): the robot file names its URDF by a relative path.
    """
    path = resources.files("pipeline.robot") / "data" / "quadruped.toml"
    if not isinstance(path, Path) or not path.is_file():
        raise RobotModelError(
            f"the shipped quadruped robot file is not on the file system ({path}); "
            "reinstall swaylab unzipped (pip install .)"
        )
    return path
