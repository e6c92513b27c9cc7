"""Reading point-cloud files (PCD, PLY, XYZ: whatever open3d reads)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import open3d as o3d

from graspd.schema.errors import InvalidArgumentError


def read_points(path: str | Path) -> np.ndarray:
    p = Path(path)
    if not p.is_file():
        raise InvalidArgumentError("cloud", f"no such file: {p}")
    pcd = o3d.io.read_point_cloud(str(p), remove_nan_points=False, remove_infinite_points=False)
    points = np.asarray(pcd.points, dtype=np.float64)
    if len(points) == 0:
        raise InvalidArgumentError("cloud", f"{p} holds no points (or is not a point-cloud file)")
    return points
