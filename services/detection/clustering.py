"""GPD's grasp clustering: keep grasps that many similar grasps agree with.

Two grasps are similar (GPD's Clustering::findClusters thresholds) when their hand axes are
within 12 degrees, the second's position lies within 5 mm of the first's hand-axis line, and
the positions are within 5 cm. Unlike GPD, which emits every grasp with enough inliers, this
is greedy in score order: the best unused grasp takes its similar grasps out of the pool and
is emitted, at the mean position of its cluster, when the cluster holds at least
``min_inliers`` other grasps. So a caller gets one grasp per cluster, best first.
"""

from __future__ import annotations

import numpy as np

from services.detection.grasps import Grasps

AXIS_ANGLE_RAD = np.radians(12.0)
AXIS_LINE_DISTANCE_M = 0.005
MAX_DISTANCE_M = 0.05


def similar_pairs(grasps: Grasps) -> np.ndarray:
    """(N, N) bool: j is similar to i (the relation is tested from i's hand axis)."""
    p = grasps.positions
    axis = grasps.rotations[:, :, 2]
    delta = p[None, :, :] - p[:, None, :]  # [i, j] = p_j - p_i
    along = np.einsum("ijk,ik->ij", delta, axis)
    perp = np.linalg.norm(delta - along[..., None] * axis[:, None, :], axis=2)
    aligned = np.abs(axis @ axis.T) >= np.cos(AXIS_ANGLE_RAD)
    return (
        aligned & (perp <= AXIS_LINE_DISTANCE_M) & (np.linalg.norm(delta, axis=2) <= MAX_DISTANCE_M)
    )


MAX_CLUSTERED = 4000  # the pairwise test holds N^2 floats: 4,000 grasps take ~0.4 GB at peak


def cluster_grasps(grasps: Grasps, min_inliers: int = 1) -> tuple[Grasps, np.ndarray]:
    """Cluster representatives best first and, for each, the number of grasps it absorbed.

    Only the best MAX_CLUSTERED grasps take part (a bound on memory)."""
    if len(grasps) == 0:
        return grasps, np.zeros(0, dtype=np.int64)
    order = np.argsort(-np.nan_to_num(grasps.scores, nan=-np.inf), kind="stable")[:MAX_CLUSTERED]
    n = len(order)
    g = grasps[order]
    sim = similar_pairs(g)
    unused = np.ones(n, dtype=bool)
    keep, sizes, means = [], [], []
    for i in range(n):  # greedy over at most MAX_CLUSTERED grasps; each step is vectorized
        if not unused[i]:
            continue
        members = sim[i] & unused
        members[i] = True
        unused &= ~members
        inliers = int(members.sum()) - 1
        if inliers >= min_inliers:
            keep.append(i)
            sizes.append(inliers)
            means.append(g.positions[members].mean(axis=0))
    idx = np.asarray(keep, dtype=np.int64)
    out = g[idx]
    if len(idx):
        out = Grasps(
            positions=np.asarray(means),
            rotations=out.rotations,
            widths=out.widths,
            scores=out.scores,
            sample_points=out.sample_points,
            frame_id=out.frame_id,
        )
    return out, np.asarray(sizes, dtype=np.int64)
