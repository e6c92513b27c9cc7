"""Simulated stereo views of one object: two depth sensors 53 degrees apart (the paper's set-up).

"Real" views carry a depth-sensor noise model in the manner of Kinect/Xtion sensors; "CAD"
views are ideal. Noise parameters (all written here, seeded per view):

- axial noise, Gaussian along the ray: sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 m (Nguyen, Izadi
  and Lovell 2012, measured on a Kinect);
- disparity quantization: depth is rounded to steps of 1/8 pixel of disparity for a 7.5 cm
  baseline and 570 px focal length (at 0.6 m about 1 mm);
- dropouts at grazing angles: a pixel is lost with probability rising linearly from 0 at 65
  degrees between ray and surface normal to 1 at 85 degrees;
- dropouts at edges: a pixel next to a depth jump of more than 2 cm is lost with probability
  0.5 (the mixed pixels a structured-light sensor discards).

Sensors: 640 x 480 pixels, 58 degrees horizontal field of view (an Asus Xtion), 0.45-0.75 m
from the object, looking at its centre from a random direction; the second sensor is the first
rotated by 53 degrees about a random axis through the object perpendicular to the first's line
of sight.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from services.detection.cloud import ViewCloud

SEPARATION_DEG = 53.0
WIDTH, HEIGHT, HFOV_DEG = 640, 480, 58.0


@dataclass(frozen=True)
class NoiseModel:
    axial_base_m: float = 0.0012
    axial_quadratic: float = 0.0019
    axial_offset_m: float = 0.4
    baseline_m: float = 0.075
    focal_px: float = 570.0
    disparity_step_px: float = 0.125
    grazing_start_deg: float = 65.0
    grazing_end_deg: float = 85.0
    edge_jump_m: float = 0.02
    edge_drop_probability: float = 0.5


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
        cos_inc = np.abs(np.einsum("hwi,hwi->hw", normals, dirs))
        angle = np.degrees(np.arccos(np.clip(cos_inc, 0.0, 1.0)))
        p_graze = np.clip(
            (angle - noise.grazing_start_deg) / (noise.grazing_end_deg - noise.grazing_start_deg),
            0.0,
            1.0,
        )
        valid &= rng.random(t.shape) >= p_graze
        z = np.where(np.isfinite(t), t * np.einsum("hwi,i->hw", dirs, forward), np.inf)
        jump = np.zeros(t.shape, dtype=bool)
        for axis in (0, 1):
            dz = np.abs(np.diff(np.where(np.isfinite(z), z, 10.0), axis=axis)) > noise.edge_jump_m
            pad = [(0, 0), (0, 0)]
            pad[axis] = (1, 0)
            jump |= np.pad(dz, pad)
            pad[axis] = (0, 1)
            jump |= np.pad(dz, pad)
        valid &= ~(jump & (rng.random(t.shape) < noise.edge_drop_probability))
        sigma = noise.axial_base_m + noise.axial_quadratic * (z - noise.axial_offset_m) ** 2
        z_noisy = z + rng.normal(size=t.shape) * np.where(np.isfinite(sigma), sigma, 0.0)
        k = noise.focal_px * noise.baseline_m / noise.disparity_step_px
        with np.errstate(divide="ignore", invalid="ignore"):
            z_quant = k / np.round(k / z_noisy)
            scale = np.where(valid, z_quant / z, 1.0)
        t = t * scale
    pts = r[..., :3] + t[..., None] * dirs
    return pts[valid & np.isfinite(t)].astype(np.float64)


def stereo_view_cloud(mesh, rng: np.random.Generator, noise: NoiseModel | None) -> ViewCloud:
    """Both sensors' points fused, each point tagged with the sensor that saw it."""
    viewpoints = stereo_viewpoints(rng)
    scene = _scene(mesh)
    parts = [render_depth_view(scene, eye, noise, rng) for eye in viewpoints]
    camera = np.concatenate([np.full(len(p), i) for i, p in enumerate(parts)])
    return ViewCloud.create(np.concatenate(parts), viewpoints=viewpoints, camera_index=camera)
