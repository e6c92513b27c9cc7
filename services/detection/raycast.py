"""Simulated depth views of meshes with open3d's RaycastingScene (no OpenGL needed).

Used by the tests (synthetic scenes whose answer is known) and by dataset generation. A view is
an ideal pinhole depth camera: the returned points are where its rays first hit the meshes.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d

from services.detection.cloud import ViewCloud


def look_at_viewpoints(
    target: np.ndarray, distance: float, azimuths_deg: list[float], elevation_deg: float
) -> np.ndarray:
    """Camera positions on a sphere around ``target`` (z up), one per azimuth."""
    az = np.radians(np.asarray(azimuths_deg, dtype=np.float64))
    el = np.radians(elevation_deg)
    offsets = np.stack(
        [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.full_like(az, np.sin(el))], axis=1
    )
    return np.asarray(target, dtype=np.float64) + distance * offsets


def render_points(
    meshes: list[o3d.geometry.TriangleMesh],
    eye: np.ndarray,
    target: np.ndarray,
    width: int = 320,
    height: int = 240,
    fov_deg: float = 45.0,
) -> np.ndarray:
    """(P, 3) world points seen by a pinhole camera at ``eye`` looking at ``target``."""
    scene = o3d.t.geometry.RaycastingScene()
    for mesh in meshes:
        scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))
    forward = np.asarray(target, dtype=np.float64) - eye
    up = [0.0, 0.0, 1.0] if abs(forward[2]) < 0.99 * np.linalg.norm(forward) else [0.0, 1.0, 0.0]
    rays = scene.create_rays_pinhole(
        fov_deg=fov_deg,
        center=list(map(float, target)),
        eye=list(map(float, eye)),
        up=up,
        width_px=width,
        height_px=height,
    )
    hit = scene.cast_rays(rays)["t_hit"].numpy()
    r = rays.numpy().reshape(-1, 6)
    t = hit.reshape(-1)
    ok = np.isfinite(t)
    return (r[ok, :3] + t[ok, None] * r[ok, 3:]).astype(np.float64)


def multi_view_cloud(
    meshes: list[o3d.geometry.TriangleMesh],
    viewpoints: np.ndarray,
    target: np.ndarray,
    **render: int | float,
) -> ViewCloud:
    """Fuse one view per viewpoint; each point keeps the index of the camera that saw it."""
    parts = [render_points(meshes, eye, target, **render) for eye in viewpoints]
    points = np.concatenate(parts)
    camera = np.concatenate([np.full(len(p), i) for i, p in enumerate(parts)])
    return ViewCloud.create(points, viewpoints=viewpoints, camera_index=camera)
