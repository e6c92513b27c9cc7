"""The plane a scene rests on (a table, a tray's floor), so that sampling can pass it over.

In a tray the floor is most of the cloud (a third to four fifths of the points, more as the
tray empties), and a sample on it yields no grasp: the hand pushed onto a flat floor closes
on nothing it can hold. GPD's reference has the same option (``sample_above_plane``: a RANSAC
plane removed from the samples). Here the plane is fitted by a seeded RANSAC over the
preprocessed points and refined by least squares on its inliers; only the samples are
filtered, the hand search and the images still see the whole cloud (the floor is what a hand
must not hit).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Points within this distance of a hypothesis count as its inliers: 1 m from a sensor the
# noise model (services/common/depth_noise.py) has an axial sigma of 1.9 mm and 2.9 mm
# quantization steps, which the 3 mm voxels average down.
INLIER_DISTANCE = 0.005
HYPOTHESES = 256
SCORED_POINTS = 4000  # hypotheses are scored on this many points drawn from the cloud


@dataclass(frozen=True)
class Plane:
    normal: np.ndarray  # (3,) unit, pointing to the side the viewpoints are on
    offset: float  # the plane is {x : normal . x = offset}
    inlier_fraction: float

    def height(self, points: np.ndarray) -> np.ndarray:
        """Signed distance (m) of each point from the plane, positive on the viewpoints' side."""
        return points @ self.normal - self.offset


def fit_support_plane(points: np.ndarray, viewpoints: np.ndarray, seed: int = 0) -> Plane | None:
    """The plane holding the most points (RANSAC, then a least-squares fit to its inliers);
    None when there are fewer than three points or all hypotheses are degenerate."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 3:
        return None
    rng = np.random.default_rng(seed)
    scored = pts if len(pts) <= SCORED_POINTS else pts[rng.choice(len(pts), SCORED_POINTS, False)]
    triplets = pts[rng.integers(0, len(pts), size=(HYPOTHESES, 3))]
    normals = np.cross(triplets[:, 1] - triplets[:, 0], triplets[:, 2] - triplets[:, 0])
    norm = np.linalg.norm(normals, axis=1)
    valid = norm > 1e-9
    if not valid.any():
        return None
    normals = normals[valid] / norm[valid, None]
    offsets = np.einsum("hk,hk->h", normals, triplets[valid, 0])
    counts = (np.abs(scored @ normals.T - offsets) <= INLIER_DISTANCE).sum(axis=0)
    best = int(np.argmax(counts))
    inliers = np.abs(pts @ normals[best] - offsets[best]) <= INLIER_DISTANCE
    centre = pts[inliers].mean(axis=0)
    if inliers.sum() >= 3:
        # The smallest principal direction of the inliers: the least-squares plane.
        _, _, vt = np.linalg.svd(pts[inliers] - centre, full_matrices=False)
        normal = vt[2]
    else:
        normal = normals[best]
    view = np.asarray(viewpoints, dtype=np.float64).reshape(-1, 3).mean(axis=0)
    if (view - centre) @ normal < 0:
        normal = -normal
    offset = float(normal @ centre)
    fraction = float((np.abs(pts @ normal - offset) <= INLIER_DISTANCE).mean())
    return Plane(normal=normal, offset=offset, inlier_fraction=fraction)
