"""Where example-robot-data 6.0.0 (the URDFs and meshes of Baxter, Panda, UR, xArm, Kinova...)
is installed: its ``share`` folder in the cmeel layout under site-packages. The robot, the
planner and services/arms all read their arms from there."""

from __future__ import annotations

import sysconfig
from pathlib import Path

PACKAGE_PREFIX = "package://example-robot-data/"
URDF_RELATIVE = Path("robots/baxter_description/urdf/baxter.urdf")


def example_robot_data_share() -> Path:
    """The installed ``share/example-robot-data`` folder (cmeel layout under site-packages)."""
    candidates = [Path(sysconfig.get_paths()["purelib"]), Path(sysconfig.get_paths()["platlib"])]
    for root in candidates:
        share = root / "cmeel.prefix" / "share" / "example-robot-data"
        if (share / URDF_RELATIVE).is_file():
            return share
    raise FileNotFoundError(
        "example-robot-data's Baxter URDF is not installed (pip install example-robot-data==6.0.0)"
    )
