"""Batched forward kinematics of the right arm (numpy, no Python loop over configurations).

Every function takes joint vectors q of shape (..., 7) in joint_names() order (radians) and
returns poses in Baxter's base frame: rotations (..., 3, 3) and positions (..., 3) in metres.
"""

from __future__ import annotations

import numpy as np

from services.planner.robot_model import ArmModel


def _rotate_z(rot: np.ndarray, q: np.ndarray) -> np.ndarray:
    """rot @ Rz(q) for batches: only the first two columns mix."""
    c, s = np.cos(q)[..., None], np.sin(q)[..., None]
    out = np.empty_like(rot)
    out[..., :, 0] = c * rot[..., :, 0] + s * rot[..., :, 1]
    out[..., :, 1] = c * rot[..., :, 1] - s * rot[..., :, 0]
    out[..., :, 2] = rot[..., :, 2]
    return out


def joint_frames(arm: ArmModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Frames F_0 .. F_6 of the seven joints' child links, after their rotations.

    Returns (rotations (..., 7, 3, 3), positions (..., 7, 3)).
    """
    q = np.asarray(q, dtype=np.float64)
    batch = q.shape[:-1]
    rots = np.empty((*batch, arm.dof, 3, 3))
    poss = np.empty((*batch, arm.dof, 3))
    r = np.broadcast_to(arm.base_to_first[:3, :3], (*batch, 3, 3))
    p = np.broadcast_to(arm.base_to_first[:3, 3], (*batch, 3))
    for j in range(arm.dof):
        if j > 0:
            o = arm.origins[j]
            p = p + r @ o[:3, 3]
            r = r @ o[:3, :3]
        r = _rotate_z(r, q[..., j])
        rots[..., j, :, :] = r
        poss[..., j, :] = p
    return rots, poss


def tool_pose(arm: ArmModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pose of ``right_gripper`` in the base frame: (rotations (..., 3, 3), positions (..., 3))."""
    rots, poss = joint_frames(arm, q)
    r6, p6 = rots[..., -1, :, :], poss[..., -1, :]
    return r6 @ arm.tool[:3, :3], p6 + r6 @ arm.tool[:3, 3]


def forward_kinematics(arm: ArmModel, q: np.ndarray) -> np.ndarray:
    """(..., 4, 4) homogeneous transforms T_base_right_gripper."""
    r, p = tool_pose(arm, q)
    t = np.zeros((*r.shape[:-2], 4, 4))
    t[..., :3, :3] = r
    t[..., :3, 3] = p
    t[..., 3, 3] = 1.0
    return t


def pose_errors(
    r_a: np.ndarray, p_a: np.ndarray, r_b: np.ndarray, p_b: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Position error (m) and rotation angle error (rad) between two batches of poses."""
    pos = np.linalg.norm(p_a - p_b, axis=-1)
    # trace(Ra^T Rb) = 1 + 2 cos(angle)
    tr = np.einsum("...ij,...ij->...", r_a, r_b)
    ang = np.arccos(np.clip(0.5 * (tr - 1.0), -1.0, 1.0))
    return pos, ang
