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


def with_absolute_mesh_paths(urdf_text: str, share: Path | None = None) -> str:
    """A URDF's text with its ``package://example-robot-data/`` paths made absolute (under
    ``share``, default the installed package's), so that pybullet loads it from anywhere."""
    root = (share or example_robot_data_share()).as_posix().rstrip("/") + "/"
    return urdf_text.replace(PACKAGE_PREFIX, root)


def resolve_mesh_path(filename: str, urdf: Path) -> Path:
    """A URDF mesh filename as a path: ``package://example-robot-data/`` in the installed
    package, ``file://`` or absolute as given, anything else beside the URDF."""
    if filename.startswith(PACKAGE_PREFIX):
        return example_robot_data_share() / filename[len(PACKAGE_PREFIX) :]
    if filename.startswith("package://"):
        raise FileNotFoundError(f"cannot resolve {filename} (only {PACKAGE_PREFIX} paths)")
    path = Path(filename.removeprefix("file://"))
    return path if path.is_absolute() else Path(urdf).parent / path
