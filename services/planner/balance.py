"""How far a grasp is from the middle of what it holds: the gravity lever arm about the pads.

Lifted, an object hangs from the pads; its weight's torque about the closing axis (the pads'
normal) is resisted only by the pads' torsional friction, while torque about the other axes
meets the pads' faces. A long object gripped near one end (a clamp by its handle) pivots out
between the pads: in the first 14 December clutter runs the large and extra-large clamps
dropped 29 of 43 times. (Measured as a utility term it did not help: docs/planner.md.)

The planner cannot see objects, so the lever arm is estimated on the cloud: the cloud is
voxelized, the occupied voxels are split into connected segments, and a grasp's segment (the
one of the voxel nearest its centre) is cut to a ball of ``radius`` around the grasp (touching
objects merge into one segment; the ball keeps a neighbour's share local). With r the vector
from the grasp's centre to that part's centroid and b the closing axis, gravity's torque
about b per unit weight is (r x -z) . b, so the lever arm is |r . (z x b)|: zero for an
object centred between the pads, and for a grasp closing vertically.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from services.planner.collision import voxel_means


def cloud_segments(points: np.ndarray, voxel: float) -> tuple[np.ndarray, np.ndarray]:
    """The cloud's occupied voxels (their point means, (V, 3)) and a segment label for each
    ((V,) int): voxels touching by a face, an edge or a corner share a segment."""
    if len(points) == 0:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    means, keys = voxel_means(points, voxel)
    pairs = cKDTree(keys).query_pairs(np.sqrt(3.0) + 1e-6, output_type="ndarray")
    n = len(keys)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return means, labels.astype(np.int64)


def gravity_lever_arms(
    centres: np.ndarray,
    binormals: np.ndarray,
    points: np.ndarray,
    voxel: float = 0.01,
    radius: float = 0.10,
) -> np.ndarray:
    """(N,) metres: each grasp's lever arm about its closing axis (see the module docstring).

    centres: (N, 3) grasp centres (the middle of the closing region), base frame, z up;
    binormals: (N, 3) unit closing directions; points: (P, 3) the cloud, tray and table
    points already removed. A grasp with no cloud within ``radius`` gets 0."""
    centres = np.asarray(centres, dtype=np.float64).reshape(-1, 3)
    out = np.zeros(len(centres))
    means, labels = cloud_segments(np.asarray(points, dtype=np.float64).reshape(-1, 3), voxel)
    if len(centres) == 0 or len(means) == 0:
        return out
    tree = cKDTree(means)
    _, nearest = tree.query(centres)
    own = labels[nearest]
    z_cross_b = np.cross(np.array([0.0, 0.0, 1.0]), np.asarray(binormals, dtype=np.float64))
    for i, near in enumerate(tree.query_ball_point(centres, radius)):
        near = np.asarray(near, dtype=np.int64)
        part = means[near[labels[near] == own[i]]]
        if len(part):
            out[i] = abs(float((part.mean(axis=0) - centres[i]) @ z_cross_b[i]))
    return out
