"""Bad robot files: each refused with one RobotModelError line naming the file and the item.

Every case is the shipped quadruped's robot file (and, where the URDF is at fault, its URDF)
copied into a temporary directory with one thing wrong.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from pipeline.errors import RobotModelError
from pipeline.robot.model import load_robot_file
from pipeline.robot.quadruped import quadruped_robot_file

SHIPPED = quadruped_robot_file()


def bad_copy(tmp: Path, toml: tuple[str, str] | None = None,
             urdf: tuple[str, str] | None = None) -> Path:
    """The shipped robot file and URDF in ``tmp`` with the first match of regex ``toml[0]``
    (``urdf[0]``) replaced by ``toml[1]`` (``urdf[1]``); the robot file's path."""
    files = {"quadruped.toml": (SHIPPED.read_text(), toml),
             "quadruped.urdf": ((SHIPPED.parent / "quadruped.urdf").read_text(), urdf)}
    for name, (text, change) in files.items():
        if change is not None:
            new = re.sub(change[0], change[1], text, count=1, flags=re.M)
            assert new != text, change
            text = new
        (tmp / name).write_text(text)
    return tmp / "quadruped.toml"


def refused(path: Path, *items: str) -> str:
    """Load ``path``; assert one RobotModelError line naming the robot file or its URDF (the
    file where the item is missing) and every item."""
    with pytest.raises(RobotModelError) as err:
        load_robot_file(path)
    message = str(err.value)
    assert "\n" not in message.strip(), message
    assert path.name in message or "quadruped.urdf" in message, message
    for item in items:
        assert item in message, message
    return message


def test_the_unchanged_copy_loads(tmp_path: Path) -> None:
    robot = load_robot_file(bad_copy(tmp_path))
    assert robot.n_legs == 4 and robot.joints_per_leg == 3


@pytest.mark.parametrize(("pattern", "replacement", "item"), [
    (r'"LF_KFE"\]', '"LF_KNEE"]', "LF_KNEE"),
    (r'foot_frame = "RH_FOOT"', 'foot_frame = "RH_TOE"', "RH_TOE"),
    (r'base_link = "base"', 'base_link = "chassis"', "chassis"),
    (r'imu_link = "imu_link"', 'imu_link = "imu_box"', "imu_box"),
    (r"^LH_HFE = ", "LH_HIP = ", "LH_HIP"),
])
def test_a_joint_or_frame_the_urdf_lacks(tmp_path: Path, pattern: str, replacement: str,
                                          item: str) -> None:
    refused(bad_copy(tmp_path, (pattern, replacement)), item)


@pytest.mark.parametrize(("joints", "item"), [
    ('"LF_HAA", "LF_KFE", "LF_HFE"', "LF_KFE"),   # out of order: not a chain from the base
    ('"LF_HAA", "LF_HFE", "RF_KFE"', "RF_KFE"),   # another leg's knee
    ('"LF_HFE", "LF_KFE", "LF_HAA"', "LF_HFE"),   # does not start at the base
])
def test_a_leg_that_is_not_one_serial_chain(tmp_path: Path, joints: str, item: str) -> None:
    path = bad_copy(tmp_path, (r'"LF_HAA", "LF_HFE", "LF_KFE"', joints))
    refused(path, "LF", item)


def test_a_foot_frame_on_another_chain(tmp_path: Path) -> None:
    refused(bad_copy(tmp_path, (r'foot_frame = "LF_FOOT"', 'foot_frame = "RF_FOOT"')),
            "RF_FOOT")


def test_joints_with_zero_effort_limits(tmp_path: Path) -> None:
    """effort="0" on the left hind knee (a parseable URDF, no usable limit)."""
    path = bad_copy(tmp_path, urdf=(r'(<joint name="LH_KFE"[^$]*?effort=)"[0-9.]+"',
                                    r'\1"0"'))
    assert 'effort="0"' in (tmp_path / "quadruped.urdf").read_text()
    message = refused(path, "LH_KFE")
    assert "effort" in message


def test_joints_without_effort_attribute(tmp_path: Path) -> None:
    """A <limit> without effort (the URDF parser rejects it): still the joint is named."""
    path = bad_copy(tmp_path, urdf=(r'(<joint name="RF_HFE"[^$]*?) effort="[0-9.]+"', r"\1"))
    message = refused(path, "RF_HFE")
    assert "effort" in message


def test_a_stand_pose_outside_the_joint_limits(tmp_path: Path) -> None:
    """Knee limits are [-2.7, -0.1] rad; a stand at +0.5 rad is refused."""
    message = refused(bad_copy(tmp_path, (r"^RF_KFE = .*$", "RF_KFE = 0.5")), "RF_KFE")
    assert "stand" in message


def test_fewer_than_four_legs(tmp_path: Path) -> None:
    """Three [[legs]] (the right hind leg's joints left on no leg)."""
    text = SHIPPED.read_text()
    leg = re.search(r'\[\[legs\]\]\nname = "RH".*?\n\n', text, flags=re.S)
    assert leg is not None
    stand = re.sub(r"^RH_.*\n", "", text.replace(leg.group(0), ""), flags=re.M)
    (tmp_path / "quadruped.urdf").write_text((SHIPPED.parent / "quadruped.urdf").read_text())
    path = tmp_path / "quadruped.toml"
    path.write_text(stand)
    message = refused(path, "legs")
    assert "3" in message and "4" in message
