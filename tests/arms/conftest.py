"""The arms' URDFs (example-robot-data 6.0.0) and a pybullet client to check them against,
disconnected at teardown."""

from __future__ import annotations

from pathlib import Path

import pytest

from services.common.robot_data import example_robot_data_share, with_absolute_mesh_paths

# name: (URDF under robots/, base link, tool link)
ARMS = {
    "panda": ("panda_description/urdf/panda.urdf", "panda_link0", "panda_hand_tcp"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "base_link", "tool0"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", "link_base", "link_eef"),
    "kinova": (
        "kinova_description/robots/kinova.urdf",
        "j2s6s200_link_base",
        "j2s6s200_end_effector",
    ),
}


def urdf_path(name: str) -> Path:
    return example_robot_data_share() / "robots" / ARMS[name][0]


def pybullet_copy(name: str, folder: Path) -> Path:
    """The URDF with absolute mesh paths, which pybullet loads from anywhere."""
    text = with_absolute_mesh_paths(urdf_path(name).read_text())
    out = folder / f"{name}.urdf"
    out.write_text(text)
    return out


@pytest.fixture
def bullet():
    import pybullet as pb

    cid = pb.connect(pb.DIRECT)
    try:
        yield pb, cid
    finally:
        pb.disconnect(cid)
