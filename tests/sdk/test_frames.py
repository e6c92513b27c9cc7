"""graspd.frames: grasps to a tool's grasp and pre-grasp poses, against poses computed by hand
(the worked example of docs/frames.md) and against the planner's own conversion for Baxter."""

from __future__ import annotations

import numpy as np
import pytest

from graspd.frames import (
    BAXTER_TCP_OFFSET_M,
    HAND_FRAME,
    PREGRASP_DISTANCE_M,
    hand_matrices,
    tool_poses,
)
from graspd.grasps import GraspSet
from graspd.schema.errors import InvalidArgumentError
from graspd.schema.transforms import quaternions_from_rotations
from services.planner import gripper
from services.planner.params import PlannerParams

# docs/frames.md, "A worked example": a top-down grasp seen by a camera looking straight down.
CAMERA_GRASP = GraspSet(
    positions=np.array([[0.20, -0.20, 0.75]]),
    quaternions=np.array([[0.5, -0.5, 0.5, 0.5]]),
    widths_m=np.array([0.05]),
    scores=np.array([0.9]),
    sample_points=np.array([[0.20, -0.20, 0.78]]),
    frame_id="camera_depth_optical_frame",
)
T_BASE_CAMERA = np.array(
    [
        [0.0, -1.0, 0.0, 0.5],
        [-1.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, -1.0, 0.8],
        [0.0, 0.0, 0.0, 1.0],
    ]
)


def test_the_worked_example_in_the_camera_frame():
    r = CAMERA_GRASP.rotations[0]
    np.testing.assert_allclose(r[:, 0], [0, 0, 1], atol=1e-12)  # approach: along the optical axis
    np.testing.assert_allclose(r[:, 1], [-1, 0, 0], atol=1e-12)  # binormal: image left
    np.testing.assert_allclose(r[:, 2], [0, -1, 0], atol=1e-12)  # axis: image up
    poses = tool_poses(CAMERA_GRASP)
    assert poses.frame_id == "camera_depth_optical_frame"
    np.testing.assert_allclose(poses.rotations[0], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(poses.grasp_positions[0], [0.20, -0.20, 0.795], atol=1e-12)
    np.testing.assert_allclose(poses.pregrasp_positions[0], [0.20, -0.20, 0.695], atol=1e-12)


def test_the_worked_example_in_the_robots_base():
    poses = tool_poses(CAMERA_GRASP, frame_pose=T_BASE_CAMERA, frame_id="base")
    assert poses.frame_id == "base" and len(poses) == 1
    # Tool z straight down, y along the base's +y, x = y x z = -x: a half turn about y.
    np.testing.assert_allclose(poses.rotations[0], np.diag([-1.0, 1.0, -1.0]), atol=1e-12)
    np.testing.assert_allclose(poses.quaternions[0], [0, 1, 0, 0], atol=1e-9)
    np.testing.assert_allclose(poses.grasp_positions[0], [0.70, -0.20, 0.005], atol=1e-12)
    np.testing.assert_allclose(poses.pregrasp_positions[0], [0.70, -0.20, 0.105], atol=1e-12)
    g, p = poses.grasp_matrices()[0], poses.pregrasp_matrices()[0]
    np.testing.assert_allclose(g[:3, 3], [0.70, -0.20, 0.005], atol=1e-12)
    np.testing.assert_allclose(p[:3, 3], [0.70, -0.20, 0.105], atol=1e-12)
    np.testing.assert_allclose(g[3], [0, 0, 0, 1])
    # The hand base itself: T_base_camera applied to the grasp, the approach straight down.
    base = tool_poses(CAMERA_GRASP, frame_pose=T_BASE_CAMERA, tcp_offset_m=0.0)
    np.testing.assert_allclose(base.grasp_positions[0], [0.70, -0.20, 0.05], atol=1e-12)
    np.testing.assert_allclose(base.rotations[0][:, 2], [0, 0, -1], atol=1e-12)
    # Another offset and distance: 2 cm pads' depth on a tool origin at the pads' centre.
    other = tool_poses(
        CAMERA_GRASP, frame_pose=T_BASE_CAMERA, tcp_offset_m=0.02, approach_distance_m=0.05
    )
    np.testing.assert_allclose(other.grasp_positions[0], [0.70, -0.20, 0.03], atol=1e-12)
    np.testing.assert_allclose(other.pregrasp_positions[0], [0.70, -0.20, 0.08], atol=1e-12)


def test_the_defaults_are_the_planners_for_baxter():
    params = PlannerParams()
    assert BAXTER_TCP_OFFSET_M == pytest.approx(params.pad_depth - gripper.PAD_CENTRE_Z)
    assert PREGRASP_DISTANCE_M == params.pregrasp_distance
    rng = np.random.default_rng(3)
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    grasps = GraspSet(
        rng.uniform(-1, 1, (50, 3)), q, np.full(50, 0.04), np.zeros(50), np.zeros((50, 3))
    )
    poses = tool_poses(grasps)
    rot = gripper.tool_rotations(grasps.rotations)
    pos = gripper.tool_positions(grasps.positions, grasps.rotations, params.pad_depth)
    np.testing.assert_allclose(poses.rotations, rot, atol=1e-12)
    np.testing.assert_allclose(poses.grasp_positions, pos, atol=1e-12)
    np.testing.assert_allclose(
        poses.pregrasp_positions,
        gripper.pregrasp_positions(pos, rot, params.pregrasp_distance),
        atol=1e-12,
    )
    np.testing.assert_allclose(poses.quaternions, quaternions_from_rotations(rot), atol=1e-12)


def test_matrices_in_and_the_hand_frame_as_the_tool():
    hands = hand_matrices(CAMERA_GRASP)
    np.testing.assert_allclose(hands[0, :3, 3], [0.20, -0.20, 0.75])
    np.testing.assert_allclose(hands[0, :3, :3], CAMERA_GRASP.rotations[0])
    same = tool_poses(hands[0])
    np.testing.assert_allclose(same.grasp_positions, tool_poses(CAMERA_GRASP).grasp_positions)
    bare = tool_poses(hands, tcp_offset_m=0.0, approach_distance_m=0.0, hand_to_tool=HAND_FRAME)
    np.testing.assert_allclose(bare.grasp_matrices(), hands, atol=1e-12)
    np.testing.assert_allclose(bare.pregrasp_matrices(), hands, atol=1e-12)
    empty = tool_poses(CAMERA_GRASP[np.zeros(1, bool)])
    assert len(empty) == 0 and empty.quaternions.shape == (0, 4)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"frame_pose": np.diag([2.0, 1.0, 1.0, 1.0])}, "frame_pose"),
        ({"frame_pose": np.eye(3)}, "frame_pose"),
        ({"hand_to_tool": np.diag([1.0, 1.0, -1.0])}, "hand_to_tool"),
        ({"hand_to_tool": np.eye(4)}, "hand_to_tool"),
        ({"approach_distance_m": -0.1}, "approach_distance_m"),
        ({"tcp_offset_m": float("nan")}, "tcp_offset_m"),
    ],
)
def test_bad_arguments_name_the_field(kwargs, field):
    with pytest.raises(InvalidArgumentError) as err:
        tool_poses(CAMERA_GRASP, **kwargs)
    assert err.value.field == field


def test_bad_grasps_name_the_field():
    with pytest.raises(InvalidArgumentError) as err:
        tool_poses(np.zeros((3, 3)))
    assert err.value.field == "grasps"
