"""Batched rigid-transform helpers. Quaternions are (x, y, z, w), as scipy and pybullet use."""

from __future__ import annotations

import numpy as np


def quaternions_from_rotations(rotations: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices -> (N, 4) unit quaternions (x, y, z, w) with w >= 0.

    Bar-Itzhack's method: the quaternion is the dominant eigenvector of a symmetric 4 x 4 matrix
    built from R, which stays accurate near 180 degrees and for slightly non-orthogonal input.
    """
    r = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
    xx, xy, xz = r[:, 0, 0], r[:, 0, 1], r[:, 0, 2]
    yx, yy, yz = r[:, 1, 0], r[:, 1, 1], r[:, 1, 2]
    zx, zy, zz = r[:, 2, 0], r[:, 2, 1], r[:, 2, 2]
    k = (
        np.stack(
            [
                np.stack([xx - yy - zz, yx + xy, zx + xz, zy - yz], axis=1),
                np.stack([yx + xy, yy - xx - zz, zy + yz, xz - zx], axis=1),
                np.stack([zx + xz, zy + yz, zz - xx - yy, yx - xy], axis=1),
                np.stack([zy - yz, xz - zx, yx - xy, xx + yy + zz], axis=1),
            ],
            axis=1,
        )
        / 3.0
    )
    _, vecs = np.linalg.eigh(k)
    q = vecs[:, :, -1]
    q[q[:, 3] < 0] *= -1.0
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def rotations_from_quaternions(quaternions: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions (x, y, z, w), normalized here -> (N, 3, 3) rotation matrices."""
    q = np.asarray(quaternions, dtype=np.float64).reshape(-1, 4)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    x, y, z, w = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=1),
        ],
        axis=1,
    )


def orthonormal_basis_from_axis(axis: np.ndarray) -> np.ndarray:
    """(N, 3) unit vectors -> (N, 3, 3) right-handed bases whose third column is the axis."""
    a = np.asarray(axis, dtype=np.float64).reshape(-1, 3)
    helper = np.where(np.abs(a[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    u = np.cross(helper, a)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(a, u)
    return np.stack([u, v, a], axis=2)
