"""Grasp averaging (paper, section V-D): "for each remaining grasp, we modify its position by
the average position of all other grasps that are similar in position and orientation".

Similar: position within ``max_distance`` (m), approach vectors within ``max_angle`` (rad) and
hand axes within ``max_angle`` up to sign (a half turn about the approach is the same grasp
for a two-finger gripper). Each grasp's new position is the mean over its similar set, itself
included; orientations are kept. The paper's reason: a grasp that many neighbours agree on is
more likely to succeed when the gripper lands slightly off through kinematic or registration
errors.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def similar_pairs(
    positions: np.ndarray, rotations: np.ndarray, max_distance: float, max_angle: float
) -> tuple[np.ndarray, np.ndarray]:
    """(i, j) index pairs (both orders and i == j included) of similar grasps."""
    n = len(positions)
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    pairs = cKDTree(positions).query_pairs(max_distance, output_type="ndarray")
    i = np.concatenate([pairs[:, 0], pairs[:, 1], np.arange(n)])
    j = np.concatenate([pairs[:, 1], pairs[:, 0], np.arange(n)])
    cos_max = np.cos(max_angle)
    approach = np.einsum("mi,mi->m", rotations[i, :, 0], rotations[j, :, 0])
    axis = np.abs(np.einsum("mi,mi->m", rotations[i, :, 2], rotations[j, :, 2]))
    keep = (approach >= cos_max - 1e-12) & (axis >= cos_max - 1e-12)
    return i[keep], j[keep]


def averaged_positions(
    positions: np.ndarray,
    rotations: np.ndarray,
    max_distance: float,
    max_angle: float,
    chunk: int = 1024,
) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) averaged positions and (N,) neighbourhood sizes (1 = no similar grasp).

    The similar sets are gathered ``chunk`` grasps at a time and summed at once, so memory
    grows with one chunk's neighbours, not with every pair: thousands of grasps on one box
    are nearly all within a centimetre of each other, and 20,000 of them made 3 GB of pairs."""
    positions = np.asarray(positions, dtype=np.float64)
    rotations = np.asarray(rotations, dtype=np.float64)
    n = len(positions)
    count = np.zeros(n, dtype=np.int64)
    sums = np.zeros((n, 3))
    if n == 0:
        return sums, count
    tree = cKDTree(positions)
    cos_max = np.cos(max_angle) - 1e-12
    for lo in range(0, n, chunk):
        hi = min(n, lo + chunk)
        near = cKDTree(positions[lo:hi]).sparse_distance_matrix(
            tree, max_distance, output_type="ndarray"
        )
        i, j = near["i"].astype(np.int64) + lo, near["j"].astype(np.int64)
        other = i != j  # each grasp is in its own set once, whatever the matrix lists
        i = np.concatenate([i[other], np.arange(lo, hi)])
        j = np.concatenate([j[other], np.arange(lo, hi)])
        approach = np.einsum("mi,mi->m", rotations[i, :, 0], rotations[j, :, 0])
        axis = np.abs(np.einsum("mi,mi->m", rotations[i, :, 2], rotations[j, :, 2]))
        keep = (approach >= cos_max) & (axis >= cos_max)
        i, j = i[keep] - lo, j[keep]
        count[lo:hi] = np.bincount(i, minlength=hi - lo)
        for k in range(3):
            sums[lo:hi, k] = np.bincount(i, weights=positions[j, k], minlength=hi - lo)
    return sums / np.maximum(count, 1)[:, None], count
