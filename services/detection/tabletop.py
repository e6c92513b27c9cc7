"""Tabletop scenes: the objects standing on the support plane, so that sampling skips the
table, its edges and whatever lies beyond it (a floor, a wall, people).

The plane is the support plane of support_plane.py, the plane holding the most points, unless
a parallel plane above it holds a large share of the cloud too: a table seen over a wider
floor, whose top is then the support (the highest such plane). Its extent is the convex hull of its
inliers seen from above (the table top as the cameras saw it). The points more than a small
height above the plane whose foot lies inside that hull are grouped by Euclidean clustering
(points within CLUSTER_DISTANCE of each other join one cluster), and a cluster is kept when its
lowest point lies within STANDING_GAP of the height cut: it stands on the table rather than
hanging over it (a lamp, an arm, the far side of a shelf). This is the classic tabletop
segmentation of PCL and ROS's tabletop_object_detector: a plane, a prism above its hull,
clusters in the prism.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import open3d as o3d

from graspd.schema.transforms import orthonormal_basis_from_axis
from services.detection.preprocess import voxelize
from services.detection.support_plane import INLIER_DISTANCE, Plane, fit_support_plane

DEFAULT_HEIGHT_M = 0.01  # points this far above the plane may belong to objects
CLUSTER_DISTANCE = 0.02  # Euclidean clustering tolerance: objects closer than this merge
STANDING_GAP = 0.02  # a kept cluster's lowest point lies within this of the height cut
MIN_CLUSTER_POINTS = 30  # fewer 3 mm voxels than this is noise, not an object
HULL_CELL = 0.01  # inliers are reduced to cells of this size before their hull is taken
# An inlier counts toward the table's extent only where its normal is within this of the
# plane's: the foot of a wall or a box beside the table also lies within 5 mm of the plane.
HULL_NORMAL_DEG = 30.0
# A parallel plane above the dominant one is the table when it holds this share of the points
# (an object's flat top holds far less) and lies within PARALLEL_DEG of it.
TABLE_SHARE = 0.15
PARALLEL_DEG = 10.0
ABOVE_DOMINANT_M = 0.02
CLUSTER_CELL = 0.01  # the points are clustered as cells of this size (then mapped back)


@dataclass(frozen=True)
class Cluster:
    indices: np.ndarray  # into the points the scene was found in
    centroid: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


@dataclass(frozen=True)
class TabletopScene:
    plane: Plane | None
    clusters: list[Cluster] = field(default_factory=list)

    def mask(self, n: int) -> np.ndarray:
        """Which of the n points belong to a kept cluster."""
        out = np.zeros(n, dtype=bool)
        for c in self.clusters:
            out[c.indices] = True
        return out


def convex_hull_2d(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise hull vertices of (N, 2) points (Andrew's monotone chain)."""
    pts = np.unique(points, axis=0)
    if len(pts) < 3:
        return pts

    def half(seq: np.ndarray) -> list[np.ndarray]:
        chain: list[np.ndarray] = []
        for p in seq:
            while len(chain) >= 2:
                a, b = chain[-2], chain[-1]
                if (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) > 0:
                    break
                chain.pop()
            chain.append(p)
        return chain

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def inside_hull(points: np.ndarray, hull: np.ndarray) -> np.ndarray:
    """Which (N, 2) points lie inside (or on) a counter-clockwise convex polygon."""
    if len(hull) < 3:
        return np.zeros(len(points), dtype=bool)
    a, b = hull, np.roll(hull, -1, axis=0)
    edge = b - a
    rel = points[:, None, :] - a[None, :, :]
    cross = edge[None, :, 0] * rel[:, :, 1] - edge[None, :, 1] * rel[:, :, 0]
    return (cross >= -1e-9).all(axis=1)


def support_plane(points: np.ndarray, viewpoints: np.ndarray, seed: int = 0) -> Plane | None:
    """The dominant plane, or the highest large plane parallel to it (a table over a floor)."""
    plane = fit_support_plane(points, viewpoints, seed)
    while plane is not None:
        above = plane.height(points) > ABOVE_DOMINANT_M
        if above.sum() < TABLE_SHARE * len(points):
            break
        higher = fit_support_plane(points[above], viewpoints, seed)
        if higher is None or higher.normal @ plane.normal < np.cos(np.radians(PARALLEL_DEG)):
            break
        share = (np.abs(higher.height(points)) <= INLIER_DISTANCE).mean()
        if share < TABLE_SHARE:
            break
        plane = Plane(higher.normal, higher.offset, float(share))
    return plane


def _clusters(points: np.ndarray) -> np.ndarray:
    """Euclidean cluster label of each point: cells of CLUSTER_CELL closer than
    CLUSTER_DISTANCE join one cluster (DBSCAN with one point per core on the cells' centroids,
    far cheaper than on every 3 mm point)."""
    centroids, _, inverse = voxelize(points, CLUSTER_CELL, [])
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(centroids))
    labels = np.asarray(pcd.cluster_dbscan(CLUSTER_DISTANCE, 1, print_progress=False))
    return labels[inverse]


def find_tabletop(
    points: np.ndarray,
    viewpoints: np.ndarray,
    seed: int = 0,
    height: float | None = None,
    normals: np.ndarray | None = None,
) -> TabletopScene:
    """The support plane and the clusters standing on it (largest first); no clusters when
    no plane is found or nothing stands on it. ``normals`` (the points' own) keep vertical
    surfaces that cross the plane out of the table's extent."""
    pts = np.asarray(points, dtype=np.float64)
    plane = support_plane(pts, viewpoints, seed)
    if plane is None:
        return TabletopScene(None)
    cut = DEFAULT_HEIGHT_M if height is None else height
    h = plane.height(pts)
    basis = orthonormal_basis_from_axis(plane.normal)[0][:, :2].T  # two vectors in the plane
    flat = pts @ basis.T
    inliers = np.abs(h) <= INLIER_DISTANCE
    if normals is not None:
        inliers &= np.abs(normals @ plane.normal) >= np.cos(np.radians(HULL_NORMAL_DEG))
    cells = np.unique(np.floor(flat[inliers] / HULL_CELL), axis=0)
    # Each cell's four corners, so that the hull covers the cells and not only their origins.
    corners = (cells[:, None, :] + np.array([[0, 0], [1, 0], [0, 1], [1, 1]])).reshape(-1, 2)
    hull = convex_hull_2d(corners * HULL_CELL)
    candidates = np.flatnonzero(h > cut)
    if len(candidates) == 0:
        return TabletopScene(plane)
    candidates = candidates[inside_hull(flat[candidates], hull)]
    if len(candidates) < MIN_CLUSTER_POINTS:
        return TabletopScene(plane)
    labels = _clusters(pts[candidates])
    clusters = []
    for label in range(labels.max() + 1 if len(labels) else 0):
        idx = candidates[labels == label]
        if len(idx) < MIN_CLUSTER_POINTS or h[idx].min() > cut + STANDING_GAP:
            continue
        c = pts[idx]
        clusters.append(Cluster(idx, c.mean(axis=0), c.min(axis=0), c.max(axis=0)))
    clusters.sort(key=lambda c: (-len(c.indices), int(c.indices[0])))
    return TabletopScene(plane, clusters)
