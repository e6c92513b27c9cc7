"""Simulated stereo views of one object: two depth sensors 53 degrees apart (the paper's set-up).

"Real" views carry a depth-sensor noise model in the manner of Kinect/Xtion sensors; "CAD"
views are ideal. The noise model (parameters and sources) lives in
services/common/depth_noise.py, shared with the simulated robot's sensors.

Sensors: 640 x 480 pixels, 58 degrees horizontal field of view (an Asus Xtion), 0.45-0.75 m
from the object, looking at its centre from a random direction; the second sensor is the first
rotated by 53 degrees about a random axis through the object perpendicular to the first's line
of sight.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d

from services.common.depth_noise import NoiseModel, noisy_depth
from services.detection.cloud import ViewCloud

SEPARATION_DEG = 53.0
WIDTH, HEIGHT, HFOV_DEG = 640, 480, 58.0


def stereo_viewpoints(rng: np.random.Generator) -> np.ndarray:
    """Two camera positions 53 degrees apart around an object at the origin."""
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    perp = np.cross(d, rng.normal(size=3))
    perp /= np.linalg.norm(perp)
    half = np.radians(SEPARATION_DEG / 2)
    dist = rng.uniform(0.45, 0.75)
    a = np.cos(half) * d + np.sin(half) * perp
    b = np.cos(half) * d - np.sin(half) * perp
    return dist * np.stack([a, b])


def _scene(mesh) -> o3d.t.geometry.RaycastingScene:
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.asarray(mesh.vertices, dtype=np.float32)),
        o3d.core.Tensor(np.asarray(mesh.faces, dtype=np.uint32)),
    )
    return scene


def render_depth_view(
    scene: o3d.t.geometry.RaycastingScene,
    eye: np.ndarray,
    noise: NoiseModel | None,
    rng: np.random.Generator,
) -> np.ndarray:
    """(P, 3) points one sensor sees of the scene (object at the origin)."""
    forward = -eye / np.linalg.norm(eye)
    up = [0.0, 0.0, 1.0] if abs(forward[2]) < 0.95 else [1.0, 0.0, 0.0]
    rays = scene.create_rays_pinhole(
        fov_deg=HFOV_DEG,
        center=[0.0, 0.0, 0.0],
        eye=list(map(float, eye)),
        up=up,
        width_px=WIDTH,
        height_px=HEIGHT,
    )
    hit = scene.cast_rays(rays)
    t = hit["t_hit"].numpy()  # (H, W) distance along unit rays
    r = rays.numpy()
    dirs = r[..., 3:]
    valid = np.isfinite(t)
    if noise is not None:
        normals = hit["primitive_normals"].numpy()
        cos_inc = np.einsum("hwi,hwi->hw", normals, dirs)
        z = np.where(np.isfinite(t), t * np.einsum("hwi,i->hw", dirs, forward), np.inf)
        z_noisy = noisy_depth(z, cos_inc, noise, rng)
        valid &= np.isfinite(z_noisy)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = t * np.where(valid, z_noisy / z, 1.0)
    pts = r[..., :3] + t[..., None] * dirs
    return pts[valid & np.isfinite(t)].astype(np.float64)


def stereo_view_cloud(mesh, rng: np.random.Generator, noise: NoiseModel | None) -> ViewCloud:
    """Both sensors' points fused, each point tagged with the sensor that saw it."""
    viewpoints = stereo_viewpoints(rng)
    scene = _scene(mesh)
    parts = [render_depth_view(scene, eye, noise, rng) for eye in viewpoints]
    camera = np.concatenate([np.full(len(p), i) for i, p in enumerate(parts)])
    return ViewCloud.create(np.concatenate(parts), viewpoints=viewpoints, camera_index=camera)
