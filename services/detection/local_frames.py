"""Local reference frame of each sample: surface normal and axis of major principal curvature.

Following ten Pas and Platt (2015), the normals of the points within a small radius give
M = sum(n n^T). Its dominant eigenvector is the surface normal (signed to agree with the
oriented point normals) and its weakest the curvature axis: the direction along which the
normals do not change (a cylinder's axis, a box edge).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.detection.neighbors import NeighborIndex


@dataclass(frozen=True)
class LocalFrames:
    samples: np.ndarray  # (Q, 3)
    normals: np.ndarray  # (Q, 3) outward (toward the cameras)
    axes: np.ndarray  # (Q, 3) curvature axis
    neighbor_counts: np.ndarray  # (Q,)

    def __getitem__(self, index: slice) -> LocalFrames:
        return LocalFrames(
            self.samples[index],
            self.normals[index],
            self.axes[index],
            self.neighbor_counts[index],
        )

    @property
    def binormals(self) -> np.ndarray:
        return np.cross(self.axes, self.normals)


def estimate_frames(
    index: NeighborIndex,
    normals: np.ndarray,
    samples: np.ndarray,
    radius: float,
    max_nn: int,
) -> LocalFrames:
    """Frames for samples that have at least one cloud point within ``radius``."""
    nbr = index.nearest(samples, radius, max_nn)
    valid = nbr >= 0
    n = normals[np.where(valid, nbr, 0)] * valid[..., None]
    m = np.einsum("qki,qkj->qij", n, n)
    _, vecs = np.linalg.eigh(m)  # ascending eigenvalues
    normal = vecs[:, :, 2]
    axis = vecs[:, :, 0]
    mean_normal = n.sum(axis=1)
    normal[np.einsum("qi,qi->q", normal, mean_normal) < 0] *= -1.0
    counts = valid.sum(axis=1)
    keep = counts > 0
    return LocalFrames(samples[keep], normal[keep], axis[keep], counts[keep])
