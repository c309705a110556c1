"""Robots nobody on the team wrote, read from the installed ``example-robot-data`` package
(optional test extra ``robots``; the tests skip without it), and small synthetic legs.

Only our leg configs (TOML) live here; the URDFs are located in the installed distribution
at test time and never copied. :func:`synthetic_urdf` writes a four-legged URDF whose legs
have any number of revolute joints (n = 2 and 7 cover the range the robot model accepts).
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import numpy as np
import pytest

from pipeline.robot.model import Robot, load_robot

ROBOTS_DIR = "cmeel.prefix/share/example-robot-data/robots"

FOREIGN = {
    # name: (urdf in the package, base link, legs as (leg, (joints), foot frame))
    "anymal_c": ("anymal_c_simple_description/urdf/anymal.urdf", "base",
                 [(leg, (f"{leg}_HAA", f"{leg}_HFE", f"{leg}_KFE"), f"{leg}_FOOT")
                  for leg in ("LF", "RF", "LH", "RH")]),
    "hyq": ("hyq_description/robots/hyq_no_sensors.urdf", "base_link",
            [(leg, (f"{leg}_haa_joint", f"{leg}_hfe_joint", f"{leg}_kfe_joint"), f"{leg}_foot")
             for leg in ("lf", "rf", "lh", "rh")]),
    "solo12": ("solo_description/robots/solo12.urdf", "base_link",
               [(leg, (f"{leg}_HAA", f"{leg}_HFE", f"{leg}_KFE"), f"{leg}_FOOT")
                for leg in ("FL", "FR", "HL", "HR")]),
    "go2": ("go2_description/urdf/go2.urdf", "base",
            [(leg, (f"{leg}_hip_joint", f"{leg}_thigh_joint", f"{leg}_calf_joint"), f"{leg}_foot")
             for leg in ("FL", "FR", "RL", "RR")]),
    "a1": ("a1_description/urdf/a1.urdf", "base",
           [(leg, (f"{leg}_hip_joint", f"{leg}_thigh_joint", f"{leg}_calf_joint"), f"{leg}_foot")
            for leg in ("FL", "FR", "RL", "RR")]),
}


def foreign_urdf(rel: str) -> Path:
    """Path of ``rel`` inside the installed example-robot-data; skips the test without it."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install '.[test,robots]')")
    path = Path(str(dist.locate_file(f"{ROBOTS_DIR}/{rel}")))
    if not path.is_file():
        pytest.skip(f"example-robot-data has no {rel}")
    return path


def leg_config(name: str, base_link: str, legs: list[tuple[str, tuple[str, ...], str]],
               foot_radius_m: float = 0.0) -> str:
    """The TOML leg config of a robot."""
    lines = ["[robot]", f'name = "{name}"', f'base_link = "{base_link}"',
             f"wheel_radius_m = {foot_radius_m}", ""]
    for leg, joints, foot in legs:
        names = ", ".join(f'"{j}"' for j in joints)
        lines += ["[[legs]]", f'name = "{leg}"', f"joints = [{names}]",
                  f'foot_frame = "{foot}"', ""]
    return "\n".join(lines)


def load_foreign(name: str, folder: Path) -> Robot:
    """The example-robot-data robot ``name`` of FOREIGN, its config written into ``folder``."""
    rel, base, legs = FOREIGN[name]
    urdf = foreign_urdf(rel)
    cfg = folder / f"{name}.toml"
    cfg.write_text(leg_config(name, base, legs))
    return load_robot(urdf, cfg)


# a generic chain: axes cycle z y y x y x z, links 0.12 m with small lateral offsets
_AXES = ("0 0 1", "0 1 0", "0 1 0", "1 0 0", "0 1 0", "1 0 0", "0 0 1")
_OFFSETS = ("0.06 0.02 -0.03", "0.12 0 0", "0.15 0.01 0", "0.02 0 -0.01", "0.13 0 0",
            "0.02 0.01 0", "0.05 0 -0.02")


def synthetic_urdf(n_joints: int, folder: Path, foot_radius_m: float = 0.0) -> Robot:
    """A 20 kg four-legged robot with n-joint legs (2 <= n <= 7) written into ``folder``:
    for n = 2 a planar hip pitch + knee pitch leg, otherwise the axes z y y x y x z cut
    to n. Limits +-2.5 rad (the knee of the 2-joint leg 0.05..2.6), effort 50 N m."""
    axes = ("0 1 0", "0 1 0") if n_joints == 2 else _AXES[:n_joints]
    offsets = ("0 0.05 0", "0.25 0 0") if n_joints == 2 else _OFFSETS[:n_joints]
    parts = ['<?xml version="1.0"?>', f'<robot name="syn{n_joints}">',
             '<link name="body"><inertial><mass value="20"/>'
             '<inertia ixx="0.3" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.6"/></inertial></link>']
    legs = []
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
    parts.append("</robot>")
    urdf = folder / f"syn{n_joints}.urdf"
    urdf.write_text("\n".join(parts))
    cfg = folder / f"syn{n_joints}.toml"
    cfg.write_text(leg_config(f"syn{n_joints}", "body", legs, foot_radius_m))
    return load_robot(urdf, cfg)


def angles_within(robot: Robot, n: int, seed: int) -> np.ndarray:
    """(n, J) random joint angles within the limits (ranges wider than 2 pi cut to +-pi)."""
    rng = np.random.default_rng(seed)
    lo = np.maximum(robot.q_min_rad, -np.pi)
    hi = np.minimum(robot.q_max_rad, np.pi)
    return rng.uniform(lo, hi, size=(n, robot.n_joints))
