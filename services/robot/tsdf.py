"""Active sensing's fusion: depth frames into a TSDF (open3d ``t.geometry.VoxelBlockGrid``).

``ScalableTSDFVolume`` returns no points in open3d 0.20.0 (docs/dependencies.md), so the
tensor VoxelBlockGrid is used, on the CPU, with a small ``block_count`` (each 8^3 block of
tsdf + weight is 4 kB; 50k blocks took 1.6 GB). The cloud is the TSDF's zero crossing.

Each extracted point is given the index of the nearest frame that saw it: the frames whose
depth image has a return within ``visibility_tolerance`` of the point's own depth at the pixel
it projects to; a point no frame passes that test for (a surface averaged from several noisy
frames) gets the nearest frame whose image it falls in.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d

from services.robot.sensors import Camera, project


class TsdfFusion:
    def __init__(
        self, voxel_size: float, trunc_voxels: float, block_resolution: int, block_count: int
    ) -> None:
        self.voxel_size = voxel_size
        self.trunc_voxels = trunc_voxels
        self.grid = o3d.t.geometry.VoxelBlockGrid(
            attr_names=("tsdf", "weight"),
            attr_dtypes=(o3d.core.float32, o3d.core.float32),
            attr_channels=((1), (1)),
            voxel_size=voxel_size,
            block_resolution=block_resolution,
            block_count=block_count,
            device=o3d.core.Device("CPU:0"),
        )

    def integrate(self, depth: np.ndarray, camera: Camera, depth_max: float) -> None:
        """Fuse one (H, W) depth image (metres, NaN = no return) seen from ``camera``."""
        img = o3d.t.geometry.Image(
            o3d.core.Tensor(np.nan_to_num(depth, nan=0.0).astype(np.float32))
        )
        intrinsic = o3d.core.Tensor(camera.intrinsic, o3d.core.float64)
        extrinsic = o3d.core.Tensor(np.linalg.inv(camera.pose), o3d.core.float64)
        blocks = self.grid.compute_unique_block_coordinates(
            img,
            intrinsic,
            extrinsic,
            depth_scale=1.0,
            depth_max=depth_max,
            trunc_voxel_multiplier=self.trunc_voxels,
        )
        self.grid.integrate(
            blocks,
            img,
            intrinsic,
            extrinsic,
            depth_scale=1.0,
            depth_max=depth_max,
            trunc_voxel_multiplier=self.trunc_voxels,
        )

    def points(self, weight_threshold: float) -> np.ndarray:
        """(P, 3) points on the fused surface."""
        pcd = self.grid.extract_point_cloud(weight_threshold=weight_threshold)
        if "positions" not in pcd.point:
            return np.zeros((0, 3))
        return pcd.point.positions.numpy().astype(np.float64)


def nearest_seeing_frame(
    points: np.ndarray, depths: list[np.ndarray], cameras: list[Camera], tolerance: float
) -> np.ndarray:
    """(P,) index of the nearest camera whose depth image saw each point (see module doc)."""
    n = len(points)
    best_seen = np.full(n, np.inf)
    best_any = np.full(n, np.inf)
    idx_seen = np.full(n, -1)
    idx_any = np.zeros(n, dtype=np.int64)
    for k, (depth, cam) in enumerate(zip(depths, cameras, strict=True)):
        u, v, z = project(points, cam)
        inside = (z > 0) & (u >= 0) & (u < cam.width) & (v >= 0) & (v < cam.height)
        dist = np.linalg.norm(points - cam.position, axis=1)
        ui = np.where(inside, u, 0).astype(np.int64)
        vi = np.where(inside, v, 0).astype(np.int64)
        measured = depth[vi, ui]
        seen = inside & np.isfinite(measured) & (np.abs(measured - z) < tolerance)
        better = seen & (dist < best_seen)
        best_seen[better], idx_seen[better] = dist[better], k
        better = inside & (dist < best_any)
        best_any[better], idx_any[better] = dist[better], k
    return np.where(idx_seen >= 0, idx_seen, idx_any)
