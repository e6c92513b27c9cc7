"""Collision geometry of Baxter's right arm and gripper as spheres, and the static robot body.

Where the geometry comes from (the URDF of example-robot-data 6.0.0):

- Arm links: each <collision> cylinder of right_upper_shoulder ... right_wrist (and the two
  "_visual" helper links that carry the long upper-arm and forearm cylinders) becomes a row of
  n = ceil(length / radius) spheres on its axis, each of radius sqrt(r^2 + (d / 2)^2) with
  d = length / n, which encloses its slice of the cylinder: the model is conservative by at
  most 12 % of the radius (7 mm on the 6 cm arm cylinders), never optimistic.
- Gripper: the hand link and gripper base cylinders, the finger bars and knuckle boxes and the
  fingertip pad cylinders, the same way (a box becomes a row along its longest edge with the
  radius of its cross-section's half diagonal). The fingers are placed open, in the wide
  finger slot (both finger joint origins moved outward by ``finger_slot_offset``, by default
  common.gripper_geometry.FINGER_SLOT_OFFSET: the robot's 3-7 cm range, docs/robot.md).
  These spheres are expressed in the ``right_gripper`` (tool) frame, so a gripper pose alone
  places them.
- Static body: the torso and pedestal meshes as the slab boxes of assets/baxter_boxes.json
  (collision_fit.py; their convex hulls are bloated), the two head collision spheres, and the
  left upper shoulder cylinder (it turns about its own axis, so it is the same for any
  left_s0). The rest of the left arm is not modelled: the planner is not told where it is.

Every sphere is attached to one of the arm's joint frames F0..F6 or to the tool frame (index
7), with its centre in that frame.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from services.common.gripper_geometry import FINGER_SLOT_OFFSET
from services.planner.robot_model import ArmModel, CollisionShape, Urdf

ASSET = Path(__file__).with_name("assets") / "baxter_boxes.json"
TOOL_FRAME = 7

# Self-collision groups: 0..6 = the links moved by joint j (F_j): upper shoulder, lower
# shoulder, upper elbow, lower elbow, upper forearm, lower forearm, wrist; 7 = the gripper.
# Arm groups checked against the static body (torso, pedestal, head, left shoulder). The upper
# and lower shoulder sit on the torso's arm mount and touch it in every configuration.
GROUPS_VS_BODY = (2, 3, 4, 5, 6, 7)
# ... except the short upper-elbow cylinder, which spans the s1 joint itself (from 5 mm behind
# the s1 axis to the e0 origin): at the chest's front corner the slab boxes are rectangular
# where the mesh is rounded, and that cylinder overlaps them for s0 past about 0.8 rad (a pose
# the robot takes freely). The long upper-arm cylinder beyond it (from 0.107 m) is checked.
PARTS_NOT_VS_BODY = ("right_upper_elbow",)
# Arm group pairs checked against each other: three or more joints apart. Neighbours and
# next-but-one neighbours overlap by construction at their shared joints.
GROUP_PAIRS = tuple((a, b) for a in range(8) for b in range(a + 3, 8))
# The URDF hangs the long upper-arm and forearm cylinders on helper links fixed to the
# previous link (right_e0_fixed, right_w0_fixed); they turn about their own axis with e0 and
# w0, so for self-collision they belong to the next link's group.
_VISUAL_GROUPS = {"right_upper_elbow_visual": 2, "right_upper_forearm_visual": 4}


@dataclass(frozen=True)
class SphereSet:
    centres: np.ndarray  # (S, 3) in the frame named by ``frame``
    radii: np.ndarray  # (S,)
    frame: np.ndarray  # (S,) 0..6 = F0..F6, 7 = tool
    group: np.ndarray  # (S,) self-collision group (GROUP_PAIRS)
    part: tuple[str, ...]  # (S,) link name, for messages and tests

    def __len__(self) -> int:
        return len(self.radii)

    def subset(self, mask: np.ndarray) -> SphereSet:
        idx = np.flatnonzero(mask)
        return SphereSet(
            self.centres[idx],
            self.radii[idx],
            self.frame[idx],
            self.group[idx],
            tuple(self.part[i] for i in idx),
        )


@dataclass(frozen=True)
class BodyModel:
    """The static robot body, in the base frame."""

    box_lo: np.ndarray  # (B, 3) axis-aligned boxes
    box_hi: np.ndarray  # (B, 3)
    sphere_centres: np.ndarray  # (K, 3)
    sphere_radii: np.ndarray  # (K,)


def spheres_for_shape(shape: CollisionShape) -> tuple[np.ndarray, np.ndarray]:
    """Spheres (centres in the link frame, radii) enclosing one primitive collision shape."""
    if shape.kind == "sphere":
        local, radii = np.zeros((1, 3)), np.array([shape.size[0]])
    elif shape.kind == "cylinder":
        r, length = shape.size
        local, radii = _row(length, r, axis=2)
    elif shape.kind == "box":
        axis = int(np.argmax(shape.size))
        others = [shape.size[i] for i in range(3) if i != axis]
        local, radii = _row(shape.size[axis], 0.5 * float(np.hypot(*others)), axis)
    else:
        raise ValueError(f"{shape.link}: no sphere model for a {shape.kind}")
    t = shape.origin
    return local @ t[:3, :3].T + t[:3, 3], radii


def _row(length: float, cross_radius: float, axis: int) -> tuple[np.ndarray, np.ndarray]:
    n = max(1, int(np.ceil(length / cross_radius - 1e-9)))
    d = length / n
    centres = np.zeros((n, 3))
    centres[:, axis] = -0.5 * length + d * (np.arange(n) + 0.5)
    return centres, np.full(n, float(np.hypot(cross_radius, 0.5 * d)))


def _link_transform(
    urdf: Urdf, arm: ArmModel, link: str, finger_open: float, slot: float
) -> tuple[int, np.ndarray]:
    """(frame index, T_frame_link) for a link rigidly attached below an arm joint frame.

    Prismatic finger joints are set to ``finger_open`` (the fraction of their travel toward
    open, 1 = fully open) and their origins moved outward by ``slot``.
    """
    t = np.eye(4)
    cur = link
    while True:
        j = urdf.parent_joint(cur)
        if j is None:
            raise ValueError(f"{link} is not below the right arm")
        if j.name in arm.joint_names:
            return arm.joint_names.index(j.name), t
        step = j.origin.copy()
        if j.kind == "prismatic":
            open_q = j.upper if abs(j.upper) > abs(j.lower) else j.lower
            outward = np.sign(open_q) * j.axis / np.linalg.norm(j.axis)
            step[:3, 3] += step[:3, :3] @ (outward * (finger_open * abs(open_q))) + outward * slot
        elif j.kind != "fixed":
            raise ValueError(f"{j.name}: a {j.kind} joint between {link} and the arm")
        t = step @ t
        cur = j.parent


def arm_spheres(
    arm: ArmModel, finger_open: float = 1.0, finger_slot_offset: float = FINGER_SLOT_OFFSET
) -> SphereSet:
    """Spheres of the right arm's links and its gripper (see the module docstring)."""
    urdf = arm.urdf
    tool_inv = np.linalg.inv(arm.tool)
    centres, radii, frames, groups, parts = [], [], [], [], []
    for link, shapes in urdf.collisions.items():
        if not shapes or not _is_right_arm(urdf, arm, link):
            continue
        frame, t = _link_transform(urdf, arm, link, finger_open, finger_slot_offset)
        on_gripper = frame == 6 and link != "right_wrist"
        group = 7 if on_gripper else _VISUAL_GROUPS.get(link, frame)
        if on_gripper:
            t = tool_inv @ t
            frame = TOOL_FRAME
        for shape in shapes:
            c, r = spheres_for_shape(shape)
            centres.append(c @ t[:3, :3].T + t[:3, 3])
            radii.append(r)
            frames.append(np.full(len(r), frame))
            groups.append(np.full(len(r), group))
            parts.extend([link] * len(r))
    return SphereSet(
        np.concatenate(centres),
        np.concatenate(radii),
        np.concatenate(frames),
        np.concatenate(groups),
        tuple(parts),
    )


def _is_right_arm(urdf: Urdf, arm: ArmModel, link: str) -> bool:
    cur = link
    while True:
        j = urdf.parent_joint(cur)
        if j is None:
            return False
        if j.name in arm.joint_names:
            return True
        cur = j.parent


def body_model(arm: ArmModel, asset: Path = ASSET) -> BodyModel:
    """Torso and pedestal boxes (asset), head spheres and the left upper shoulder (URDF)."""
    data = json.loads(asset.read_text())
    lo, hi = [], []
    for boxes in data["boxes"].values():
        for b in boxes:
            lo.append(b["lo"])
            hi.append(b["hi"])
    urdf = arm.urdf
    centres, radii = [], []
    for link in ("collision_head_link_1", "collision_head_link_2", "left_upper_shoulder"):
        t = (
            urdf.fixed_transform("base", urdf.parent_joint(link).parent)
            @ urdf.parent_joint(link).origin
        )
        for shape in urdf.collisions[link]:
            c, r = spheres_for_shape(shape)
            centres.append(c @ t[:3, :3].T + t[:3, 3])
            radii.append(r)
    return BodyModel(np.array(lo), np.array(hi), np.concatenate(centres), np.concatenate(radii))


@dataclass(frozen=True)
class GripperDimensions:
    """Measured off the sphere model's source shapes, in the tool frame (metres)."""

    open_gap: float  # between the open pads' inner faces
    palm_z: float  # top face of the finger knuckles (the deepest an object can go)


def gripper_dimensions(
    arm: ArmModel, finger_slot_offset: float = FINGER_SLOT_OFFSET
) -> GripperDimensions:
    urdf = arm.urdf
    tool_inv = np.linalg.inv(arm.tool)
    pads, palm = [], []
    for link, shapes in urdf.collisions.items():
        if not shapes or not _is_right_arm(urdf, arm, link):
            continue
        _, t = _link_transform(urdf, arm, link, 1.0, finger_slot_offset)
        t = tool_inv @ t
        for s in shapes:
            o = t @ s.origin
            if link.endswith("_finger_tip") and s.kind == "cylinder":
                pads.append(abs(o[1, 3]) - s.size[0])
            elif link.endswith("_finger") and s.kind == "box":
                # the knuckle: the finger box that is short along the approach
                extent = np.abs(o[:3, :3]) @ s.size
                if extent[2] < 0.05:
                    palm.append(o[2, 3] + 0.5 * extent[2])
    return GripperDimensions(2.0 * min(pads), max(palm))
