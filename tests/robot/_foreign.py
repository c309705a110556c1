"""Robots nobody on the team wrote, read from the installed ``example-robot-data`` package
(optional test extra ``robots``; the tests skip without it) with our robot files of
tests/robot/robots, and small synthetic legs: :func:`synthetic_urdf` writes a four-legged
URDF whose legs have any number of revolute joints (n = 2 and 7 cover the range the robot
model accepts).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline.robot.model import Robot, load_robot, load_robot_file
from tests.robot.test_public_urdfs import public_urdf, robot_file

PUBLIC_3_JOINT = ("a1", "anymal_c", "go2", "hyq", "solo12")
"""Public quadrupeds (example-robot-data) with 3-joint legs: robot files in tests/robot/robots."""


def load_public(name: str, folder: Path) -> Robot:
    """The example-robot-data robot ``name`` with our robot file (written into ``folder``
    with its URDF path; skips without the package)."""
    return load_robot_file(robot_file(folder, name, public_urdf(name)))


def leg_config(name: str, base_link: str, legs: list[tuple[str, tuple[str, ...], str]],
               foot_radius_m: float = 0.0, stand: dict[str, float] | None = None) -> str:
    """The TOML leg config of a robot, with its ``[stand]`` angles (rad)."""
    lines = ["[robot]", f'name = "{name}"', f'base_link = "{base_link}"',
             f"foot_radius_m = {foot_radius_m}", ""]
    for leg, joints, foot in legs:
        names = ", ".join(f'"{j}"' for j in joints)
        lines += ["[[legs]]", f'name = "{leg}"', f"joints = [{names}]",
                  f'foot_frame = "{foot}"', ""]
    lines += ["[stand]"] + [f"{j} = {v!r}" for j, v in (stand or {}).items()]
    return "\n".join(lines) + "\n"


# a generic chain: axes cycle z y y x y x z, links 0.12 m with small lateral offsets
_AXES = ("0 0 1", "0 1 0", "0 1 0", "1 0 0", "0 1 0", "1 0 0", "0 0 1")
_OFFSETS = ("0.06 0.02 -0.03", "0.12 0 0", "0.15 0.01 0", "0.02 0 -0.01", "0.13 0 0",
            "0.02 0.01 0", "0.05 0 -0.02")


def synthetic_urdf(n_joints: int, folder: Path, foot_radius_m: float = 0.0) -> Robot:
    """A 20 kg four-legged robot with n-joint legs (2 <= n <= 7) written into ``folder``:
    for n = 2 a planar hip pitch + knee pitch leg, otherwise the axes z y y x y x z cut
    to n. Limits +-2.5 rad (the knee of the 2-joint leg 0.05..2.6), effort 50 N m; the
    stand: all zeros (the 2-joint leg: hip 0.4, knee 1.2 rad)."""
    axes = ("0 1 0", "0 1 0") if n_joints == 2 else _AXES[:n_joints]
    offsets = ("0 0.05 0", "0.25 0 0") if n_joints == 2 else _OFFSETS[:n_joints]
    parts = ['<?xml version="1.0"?>', f'<robot name="syn{n_joints}">',
             '<link name="body"><inertial><mass value="20"/>'
             '<inertia ixx="0.3" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.6"/></inertial></link>']
    legs = []
    stand: dict[str, float] = {}
    for li, (x, y) in enumerate(((0.3, 0.15), (0.3, -0.15), (-0.3, 0.15), (-0.3, -0.15))):
        parent = "body"
        joints = []
        for k in range(n_joints):
            link = f"l{li}_{k}"
            joint = f"l{li}_j{k}"
            origin = f"{x} {y} 0" if k == 0 else offsets[k]
            lo, hi = (0.05, 2.6) if (n_joints == 2 and k == 1) else (-2.5, 2.5)
            parts.append(f'<link name="{link}"><inertial><origin xyz="0.05 0 0"/>'
                         '<mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" '
                         'iyz="0" izz="0.001"/></inertial></link>')
            parts.append(f'<joint name="{joint}" type="revolute"><parent link="{parent}"/>'
                         f'<child link="{link}"/><origin xyz="{origin}" rpy="0 0.1 0"/>'
                         f'<axis xyz="{axes[k]}"/><limit lower="{lo}" upper="{hi}" effort="50" '
                         'velocity="5"/></joint>')
            parent = link
            joints.append(joint)
        foot = f"l{li}_foot"
        parts.append(f'<link name="{foot}"/>')
        parts.append(f'<joint name="{foot}_fixed" type="fixed"><parent link="{parent}"/>'
                     f'<child link="{foot}"/><origin xyz="0.2 0 0"/></joint>')
        legs.append((f"leg{li + 1}", tuple(joints), foot))
        if n_joints == 2:
            stand.update({joints[0]: 0.4, joints[1]: 1.2})
    parts.append("</robot>")
    urdf = folder / f"syn{n_joints}.urdf"
    urdf.write_text("\n".join(parts))
    cfg = folder / f"syn{n_joints}.toml"
    cfg.write_text(leg_config(f"syn{n_joints}", "body", legs, foot_radius_m, stand))
    return load_robot(urdf, cfg)


def angles_within(robot: Robot, n: int, seed: int) -> np.ndarray:
    """(n, J) random joint angles within the limits (ranges wider than 2 pi cut to +-pi)."""
    rng = np.random.default_rng(seed)
    lo = np.maximum(robot.q_min_rad, -np.pi)
    hi = np.minimum(robot.q_max_rad, np.pi)
    return rng.uniform(lo, hi, size=(n, robot.n_joints))
