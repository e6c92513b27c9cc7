"""Baxter's URDF from example-robot-data 6.0.0, processed into a copy pybullet can load.

The shipped file names its meshes ``package://example-robot-data/...``, which pybullet resolves
only while the file stays where it was installed, and its electric gripper's fingers sit in the
narrow slot (pad gap 4.5-46.2 mm). The processed copy, written once into a cache folder and
keyed by a hash of the source and of the edits, has:

- absolute mesh paths;
- both finger joints' origins moved 11.75 mm (FINGER_SLOT_OFFSET) outward, the wide slot: a
  pad gap of 30.0-71.7 mm between the pads' true cylinders (loaded with
  URDF_USE_IMPLICIT_CYLINDER), the paper's 3-7 cm. docs/robot.md ("The gripper") moves them
  12.75 mm, measured on the pads' mesh approximation, which is 1 mm fatter each side; with
  true cylinders that gives 32.0-73.7 mm (tests check it);
- an inertial on the empty ``base`` link (silences a warning; the base is fixed);
- optionally no ``<visual>`` elements: pybullet loads it in ~0.04 s instead of ~1.3 s. Physics
  never needs the visuals; only the renderer does, and it loads the visual copy in a client of
  its own on the first render (services/robot/render.py).
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

from graspd.schema.files import write_atomic
from services.common.gripper_geometry import FINGER_SLOT_OFFSET
from services.common.robot_data import (
    PACKAGE_PREFIX,
    URDF_RELATIVE,
    example_robot_data_share,
    with_absolute_mesh_paths,
)

__all__ = ["PACKAGE_PREFIX", "URDF_RELATIVE", "example_robot_data_share"]

# Finger joint origins (y, metres, as the URDF writes them) in the shipped narrow slot, and
# which way is outward; the wide slot is FINGER_SLOT_OFFSET further out: old y -> new y.
_NARROW_SLOT_Y = {
    "r_gripper_l_finger_joint": ("-0.0015", 1.0),
    "r_gripper_r_finger_joint": ("0.0015", -1.0),
}
FINGER_SLOT_Y = {
    joint: (y, f"{float(y) + outward * FINGER_SLOT_OFFSET:.5f}")
    for joint, (y, outward) in _NARROW_SLOT_Y.items()
}
_EDIT_VERSION = "3"  # bump when the edits below change, so old cached copies are not reused


def _move_finger_slot(text: str) -> str:
    for joint, (old_y, new_y) in FINGER_SLOT_Y.items():
        pattern = re.compile(
            rf'(<joint name="{joint}" type="prismatic">\s*<origin rpy="[^"]*" xyz="0\.0 )'
            rf"{re.escape(old_y)}( 0\.02\"/>)"
        )
        text, count = pattern.subn(rf"\g<1>{new_y}\g<2>", text)
        if count != 1:
            raise ValueError(f"could not move {joint} to the wide slot: URDF layout changed")
    return text


def process_urdf_text(text: str, share: Path, visuals: bool) -> str:
    """The shipped URDF text -> absolute mesh paths, wide finger slot, visuals kept or dropped."""
    text = with_absolute_mesh_paths(text, share)
    text = _move_finger_slot(text)
    # The empty base link makes pybullet warn on every load; a fixed base ignores its mass.
    text = text.replace(
        '<link name="base">\n  </link>',
        '<link name="base"><inertial><mass value="1"/>'
        '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>',
    )
    if not visuals:
        text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.DOTALL)
    return text


def processed_urdf(cache_dir: Path, visuals: bool) -> Path:
    """Path of the processed Baxter URDF in ``cache_dir``, written on first use."""
    share = example_robot_data_share()
    source = (share / URDF_RELATIVE).read_text()
    key = hashlib.sha256(
        f"{_EDIT_VERSION}|{visuals}|{share}|".encode() + source.encode()
    ).hexdigest()[:16]
    target = Path(cache_dir) / f"baxter_{'visual' if visuals else 'physics'}_{key}.urdf"
    if not target.is_file():
        write_atomic(target, process_urdf_text(source, share, visuals))
    return target
