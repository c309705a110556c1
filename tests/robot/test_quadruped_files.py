"""The shipped quadruped's files: the generator's output, installed as package data, and a
physically valid model (masses and inertias read back by Pinocchio, not from the generator)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pinocchio as pin

from pipeline.robot.quadruped import (
    quadruped_robot_file,
    quadruped_robot_toml,
    quadruped_urdf,
)

PKG_DATA = Path(__file__).resolve().parents[2] / "pipeline" / "robot" / "data"


def test_shipped_files_are_the_generator_output() -> None:
    assert (PKG_DATA / "quadruped.urdf").read_text() == quadruped_urdf()
    assert (PKG_DATA / "quadruped.toml").read_text() == quadruped_robot_toml()


def test_robot_file_is_located_as_package_data() -> None:
    path = quadruped_robot_file()
    assert path.resolve() == (PKG_DATA / "quadruped.toml").resolve()
    cfg = tomllib.loads(path.read_text())
    assert (path.parent / cfg["robot"]["urdf"]).is_file()
    pyproject = tomllib.loads((PKG_DATA.parents[2] / "pyproject.toml").read_text())
    patterns = pyproject["tool"]["setuptools"]["package-data"]["*"]
    assert "*.urdf" in patterns and "*.toml" in patterns


def test_every_body_is_physically_valid() -> None:
    """Pinocchio's parse of the URDF: 50-90 kg in all, every body's rotational inertia
    about its CoM positive definite with principal moments obeying the triangle inequality."""
    model = pin.buildModelFromUrdf(str(PKG_DATA / "quadruped.urdf"), pin.JointModelFreeFlyer())
    assert 50.0 <= pin.computeTotalMass(model) <= 90.0
    assert model.njoints == 2 + 12
    for jid in range(1, model.njoints):
        inertia = model.inertias[jid]
        assert inertia.mass > 0
        moments = np.linalg.eigvalsh(np.asarray(inertia.inertia))
        assert moments.min() > 0
        a, b, c = np.sort(moments)
        assert a + b >= c
