"""The pinhole camera both sides use: the service back-projects depth images with it, and
``graspd detect --png`` draws a depth image with it, so the two cannot disagree."""

from __future__ import annotations

import numpy as np

# Metres per stored unit of an integer depth image when none is given: millimetres, what
# most depth sensors store (the inverse of open3d's depth_scale=1000).
DEFAULT_INTEGER_SCALE = 0.001


def camera_points(z: np.ndarray, fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """(H * W, 3) points, row-major, of an (H, W) depth in metres (NaN where none), in the
    optical frame: pixel (u, v) at depth z is ((u - cx) z / fx, (v - cy) z / fy, z)."""
    h, w = z.shape
    u = np.arange(w, dtype=np.float64)[None, :]
    v = np.arange(h, dtype=np.float64)[:, None]
    return np.stack([(u - cx) * z / fx, (v - cy) * z / fy, z], axis=-1).reshape(-1, 3)
