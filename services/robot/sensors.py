"""Simulated depth sensors: pinhole cameras rendered by ray casting the scene's meshes.

Depth comes from open3d's ``t.geometry.RaycastingScene`` over the objects' visual meshes (YCB,
16k triangles each) at their current pybullet poses plus the table, tray and bin boxes: exact
geometry, about 30 ms for 640 x 480, and surface normals for the noise model's grazing-angle
dropouts, where pybullet's ER_TINY_RENDERER takes 100-200 ms and gives only a z-buffer of the
(coarser) visual shapes. The robot itself is not in the ray-cast scene: captures are taken with
the arm at its home pose over the bin, outside the static sensors' crop region, and the wrist
sensor looks past the gripper, so in this layout it would only ever be cropped away.

Frames: a camera pose is T_base_camera with the optical convention (+x right, +y down, +z
forward); depth is z along the optical axis, NaN where there is no return.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from services.common.depth_noise import NoiseModel, noisy_depth
from services.robot.settings import CameraSettings


@dataclass(frozen=True)
class Camera:
    """A pinhole depth camera: pose T_base_camera (4, 4) and intrinsics in pixels."""

    name: str
    pose: np.ndarray
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @property
    def position(self) -> np.ndarray:
        return self.pose[:3, 3].copy()

    @property
    def intrinsic(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])


def make_camera(name: str, pose: np.ndarray, settings: CameraSettings) -> Camera:
    f = (settings.width / 2) / np.tan(np.radians(settings.hfov_deg) / 2)
    return Camera(
        name,
        np.asarray(pose, dtype=np.float64),
        settings.width,
        settings.height,
        f,
        f,
        settings.width / 2 - 0.5,  # pixel centres at integer coordinates
        settings.height / 2 - 0.5,
    )


def pose_from(position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = rotation
    t[:3, 3] = position
    return t


def pixel_rays(camera: Camera) -> np.ndarray:
    """(H*W, 3) ray directions in the camera frame with z = 1, row-major pixels."""
    u, v = np.meshgrid(np.arange(camera.width), np.arange(camera.height))
    x = (u.reshape(-1) - camera.cx) / camera.fx
    y = (v.reshape(-1) - camera.cy) / camera.fy
    return np.stack([x, y, np.ones_like(x)], axis=1)


class RayCaster:
    """A ray-casting scene of posed triangle meshes (built once per capture)."""

    def __init__(self, meshes: list[tuple[np.ndarray, np.ndarray]]) -> None:
        self.scene = o3d.t.geometry.RaycastingScene()
        for vertices, faces in meshes:
            self.scene.add_triangles(
                o3d.core.Tensor(np.ascontiguousarray(vertices, dtype=np.float32)),
                o3d.core.Tensor(np.ascontiguousarray(faces, dtype=np.uint32)),
            )

    def depth(self, camera: Camera) -> tuple[np.ndarray, np.ndarray]:
        """(z (H, W) metres with inf = no hit, |cos| between ray and surface normal (H, W))."""
        dirs_cam = pixel_rays(camera)
        r, origin = camera.pose[:3, :3], camera.pose[:3, 3]
        dirs = dirs_cam @ r.T
        rays = np.concatenate([np.broadcast_to(origin, dirs.shape), dirs], axis=1)
        ans = self.scene.cast_rays(o3d.core.Tensor(rays.astype(np.float32)))
        # With z = 1 directions, the ray parameter t is the depth along the optical axis.
        z = ans["t_hit"].numpy().astype(np.float64)
        normals = ans["primitive_normals"].numpy().astype(np.float64)
        cos = np.abs(np.einsum("ij,ij->i", normals, dirs)) / np.linalg.norm(dirs, axis=1)
        shape = (camera.height, camera.width)
        return z.reshape(shape), cos.reshape(shape)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Unsigned distance (m) of each point to the nearest triangle."""
        q = o3d.core.Tensor(np.ascontiguousarray(points, dtype=np.float32))
        return self.scene.compute_distance(q).numpy().astype(np.float64)


def sense_depth(
    caster: RayCaster,
    camera: Camera,
    settings: CameraSettings,
    noise: NoiseModel | None,
    rng: np.random.Generator,
) -> np.ndarray:
    """(H, W) depth as the sensor reports it: NaN outside its range or where dropped."""
    z, cos = caster.depth(camera)
    z = np.where((z >= settings.min_depth) & (z <= settings.max_depth), z, np.nan)
    if noise is not None:
        z = noisy_depth(z, cos, noise, rng)
    return z


def depth_to_points(depth: np.ndarray, camera: Camera) -> np.ndarray:
    """(P, 3) base-frame points of the valid pixels of ``depth``."""
    z = depth.reshape(-1)
    ok = np.isfinite(z)
    pts_cam = pixel_rays(camera)[ok] * z[ok, None]
    return pts_cam @ camera.pose[:3, :3].T + camera.pose[:3, 3]


def crop_box(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Boolean mask of the points inside the axis-aligned box [lo, hi]."""
    return np.all((points >= lo) & (points <= hi), axis=1)


def project(points: np.ndarray, camera: Camera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(u, v, z) of base-frame points in ``camera``: pixel column, row (rounded) and depth."""
    r, t = camera.pose[:3, :3], camera.pose[:3, 3]
    pc = (points - t) @ r
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.rint(camera.fx * pc[:, 0] / pc[:, 2] + camera.cx)
        v = np.rint(camera.fy * pc[:, 1] / pc[:, 2] + camera.cy)
    return u, v, pc[:, 2]
