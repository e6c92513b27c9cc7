"""From grasps (GPD's hand frame) to a robot tool's grasp and pre-grasp poses, batched.

A grasp's rotation has columns approach a (toward the object), binormal b (the closing
direction) and hand axis c = a x b; its position is the centre of the hand base, and GPD's
fingers reach ``hand.depth`` (6 cm by default) from it along a. A robot's tool frame is the
hand frame turned by a fixed rotation (``hand_to_tool``) and moved ``tcp_offset_m`` along the
approach; the pre-grasp is the grasp pose backed off ``approach_distance_m`` along the approach.
The defaults are those of graspd's planner for Baxter's ``right_gripper``
(services/planner/gripper.py): tool z = a, tool y = b, tool x = -c, the origin 4.5 cm along a
from the hand base, the pre-grasp 10 cm back. docs/frames.md works an example through.

    from graspd.frames import tool_poses
    poses = tool_poses(grasps, frame_pose=T_base_camera)
    poses.grasp_positions[0], poses.quaternions[0]      # the best grasp's tool pose (x, y, z, w)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspd.grasps import GraspSet
from graspd.schema import wire
from graspd.schema.errors import InvalidArgumentError
from graspd.schema.transforms import quaternions_from_rotations

__all__ = [
    "BAXTER_TCP_OFFSET_M",
    "HAND_FRAME",
    "PREGRASP_DISTANCE_M",
    "Z_APPROACH_Y_CLOSING",
    "ToolPoses",
    "hand_matrices",
    "tool_poses",
]

# The tool's axes (columns) in hand-frame coordinates: tool x = -c, y = b (closing), z = a
# (approach). Baxter's grippers, and the "z out of the flange, y along the fingers' travel"
# convention of most parallel-jaw tool frames, are this.
Z_APPROACH_Y_CLOSING = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
# A tool frame that is GPD's hand frame itself (x = approach, y = closing).
HAND_FRAME = np.eye(3)
# graspd's planner for Baxter: the pads centred pad_depth = 3 cm along the approach from the
# hand base (the middle of GPD's 6 cm fingers), and right_gripper's origin 1.5 cm beyond the
# pads' centre (PAD_CENTRE_Z = -0.015 m in that frame): 0.03 + 0.015 m.
BAXTER_TCP_OFFSET_M = 0.045
# The planner's pregrasp_distance.
PREGRASP_DISTANCE_M = 0.10


@dataclass(frozen=True)
class ToolPoses:
    """N tool poses in ``frame_id``: one rotation per grasp, shared by the grasp and the
    pre-grasp (the tool moves straight along its approach between them)."""

    rotations: np.ndarray  # (N, 3, 3) tool axes as columns
    grasp_positions: np.ndarray  # (N, 3) tool origin at the grasp, metres
    pregrasp_positions: np.ndarray  # (N, 3) tool origin at the pre-grasp
    frame_id: str = ""

    def __len__(self) -> int:
        return len(self.rotations)

    @property
    def quaternions(self) -> np.ndarray:
        """(N, 4) x, y, z, w with w >= 0 (geometry_msgs/Quaternion's order)."""
        if len(self) == 0:
            return np.zeros((0, 4))
        return quaternions_from_rotations(self.rotations)

    def grasp_matrices(self) -> np.ndarray:
        """(N, 4, 4) T_frame_tool at the grasp."""
        return _matrices(self.rotations, self.grasp_positions)

    def pregrasp_matrices(self) -> np.ndarray:
        """(N, 4, 4) T_frame_tool at the pre-grasp."""
        return _matrices(self.rotations, self.pregrasp_positions)


def _matrices(rotations: np.ndarray, positions: np.ndarray) -> np.ndarray:
    m = np.zeros((len(rotations), 4, 4))
    m[:, :3, :3] = rotations
    m[:, :3, 3] = positions
    m[:, 3, 3] = 1.0
    return m


def _rotation(r: object, field: str) -> np.ndarray:
    a = np.asarray(r, dtype=np.float64)
    if a.shape != (3, 3) or not np.isfinite(a).all():
        raise InvalidArgumentError(field, f"must be a finite 3 x 3 rotation, got shape {a.shape}")
    if not np.allclose(a.T @ a, np.eye(3), atol=1e-6) or np.linalg.det(a) < 0:
        raise InvalidArgumentError(field, "must be a rotation (orthonormal, determinant +1)")
    return a


def hand_matrices(grasps: GraspSet) -> np.ndarray:
    """(N, 4, 4) T_frame_hand of each grasp: columns approach, binormal, axis, position."""
    return _matrices(grasps.rotations, grasps.positions)


def tool_poses(
    grasps: GraspSet | np.ndarray,
    *,
    tcp_offset_m: float = BAXTER_TCP_OFFSET_M,
    approach_distance_m: float = PREGRASP_DISTANCE_M,
    hand_to_tool: np.ndarray = Z_APPROACH_Y_CLOSING,
    frame_pose: np.ndarray | None = None,
    frame_id: str | None = None,
) -> ToolPoses:
    """The grasp and pre-grasp poses of a robot's tool frame for each grasp.

    ``grasps``: a GraspSet, or hand frames as (N, 4, 4) / (4, 4) matrices (T_frame_hand).
    ``tcp_offset_m``: where the tool frame's origin goes at the grasp, in metres along the
    approach from the hand base (GPD's fingers span 0 to 0.06): the depth at which the tool's
    fingers should be centred, plus how far the tool origin lies beyond that point along the
    fingers (minus, if it lies behind: a flange frame). ``approach_distance_m``: the pre-grasp
    backs off this far along the approach. ``hand_to_tool``: the tool's axes (columns) in the
    hand frame's coordinates, R_tool = R_hand @ hand_to_tool. ``frame_pose``: a 4 x 4 rigid
    T_target_frame (e.g. the camera's pose in the robot's base) to express the poses in the
    target frame instead of the grasps' frame; ``frame_id`` names the result's frame (default
    the grasps')."""
    if isinstance(grasps, GraspSet):
        rot, pos = grasps.rotations, grasps.positions
        fid = grasps.frame_id
    else:
        m = np.asarray(grasps, dtype=np.float64)
        if m.shape == (4, 4):
            m = m[None]
        if m.ndim != 3 or m.shape[1:] != (4, 4):
            raise InvalidArgumentError(
                "grasps", f"must be a GraspSet or (N, 4, 4) hand matrices, got shape {m.shape}"
            )
        rot, pos, fid = m[:, :3, :3], m[:, :3, 3], ""
    for name, value in (
        ("tcp_offset_m", tcp_offset_m),
        ("approach_distance_m", approach_distance_m),
    ):
        if not np.isfinite(value):
            raise InvalidArgumentError(name, f"must be finite, got {value}")
    if approach_distance_m < 0:
        raise InvalidArgumentError(
            "approach_distance_m", f"must not be negative, got {approach_distance_m}"
        )
    to_tool = _rotation(hand_to_tool, "hand_to_tool")
    if frame_pose is not None:
        wire.pose_from_matrix(frame_pose, "frame_pose")  # refuses a non-rigid transform
        t = np.asarray(frame_pose, dtype=np.float64)
        rot = np.einsum("ij,njk->nik", t[:3, :3], rot)
        pos = pos @ t[:3, :3].T + t[:3, 3]
    approach = rot[:, :, 0]
    grasp_pos = pos + float(tcp_offset_m) * approach
    return ToolPoses(
        rotations=rot @ to_tool,
        grasp_positions=grasp_pos,
        pregrasp_positions=grasp_pos - float(approach_distance_m) * approach,
        frame_id=fid if frame_id is None else frame_id,
    )
