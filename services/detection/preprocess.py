"""Preprocessing of Algorithm 1's input: finite points, workspace crop, voxels, oriented normals."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import open3d as o3d

from graspd.schema.errors import InvalidArgumentError
from services.detection.cloud import ViewCloud
from services.detection.params import CandidateParams
from services.detection.visibility import VisibilityModel


@dataclass(frozen=True)
class PreparedCloud:
    points: np.ndarray  # (M, 3) voxel centroids
    normals: np.ndarray  # (M, 3) unit, each pointing toward a camera that saw the point
    seen_by: np.ndarray  # (M, V) bool
    viewpoints: np.ndarray  # (V, 3)
    voxel_of_input: np.ndarray  # (N,) voxel index of every input point, -1 where dropped
    visibility: VisibilityModel
    frame_id: str = ""


def voxelize(
    points: np.ndarray, voxel_size: float, extra: list[np.ndarray]
) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
    """Average points (and per-point float attributes in ``extra``) over a voxel grid anchored
    at the origin. Returns centroids, averaged extras, and each input point's voxel index."""
    keys = np.floor(points / voxel_size).astype(np.int64)
    keys -= keys.min(axis=0)
    dims = keys.max(axis=0) + 1
    flat = (keys[:, 0] * dims[1] + keys[:, 1]) * dims[2] + keys[:, 2]
    _, inverse, counts = np.unique(flat, return_inverse=True, return_counts=True)

    def mean(values: np.ndarray) -> np.ndarray:
        cols = [np.bincount(inverse, weights=values[:, i]) for i in range(values.shape[1])]
        return np.stack(cols, axis=1) / counts[:, None]

    return mean(points), [mean(e.astype(np.float64)) for e in extra], inverse


def prepare_cloud(
    cloud: ViewCloud, params: CandidateParams, timings: dict[str, float] | None = None
) -> PreparedCloud:
    t0 = time.perf_counter()
    finite = np.isfinite(cloud.points).all(axis=1)
    keep = finite.copy()
    if params.workspace is not None:
        keep[finite] = params.workspace.contains(cloud.points[finite])
        if not keep.any():
            raise InvalidArgumentError(
                "workspace",
                f"no finite point lies inside [{params.workspace.lower.tolist()}, "
                f"{params.workspace.upper.tolist()}]",
            )
    kept_idx = np.flatnonzero(keep)
    extra = [cloud.seen_by[kept_idx]]
    if cloud.normals is not None:
        extra.append(np.nan_to_num(cloud.normals[kept_idx]))
    points, averaged, inverse = voxelize(cloud.points[kept_idx], params.voxel_size, extra)
    seen_by = averaged[0] > 0
    voxel_of_input = np.full(len(cloud.points), -1, dtype=np.int64)
    voxel_of_input[kept_idx] = inverse
    # The camera's observations include what the crop removed: a background behind the
    # workspace still tells which rays were blocked.
    visibility = VisibilityModel.from_cloud(
        cloud.points[finite],
        cloud.seen_by[finite],
        cloud.viewpoints,
        pixel_size=params.voxel_size,
        tolerance=params.voxel_size,
    )
    t1 = time.perf_counter()

    if cloud.normals is not None:
        normals = averaged[1]
    else:
        pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
        pcd.estimate_normals(
            o3d.geometry.KDTreeSearchParamHybrid(params.normals_radius, params.normals_max_nn)
        )
        normals = np.asarray(pcd.normals)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.divide(normals, length, out=np.zeros_like(normals), where=length > 1e-12)
    camera = cloud.viewpoints[np.argmax(seen_by, axis=1)]
    flip = np.einsum("ij,ij->i", normals, camera - points) < 0
    normals[flip] *= -1.0
    t2 = time.perf_counter()
    if timings is not None:
        timings["preprocess"] = t1 - t0
        timings["normals"] = t2 - t1
    return PreparedCloud(
        points, normals, seen_by, cloud.viewpoints, voxel_of_input, visibility, cloud.frame_id
    )
