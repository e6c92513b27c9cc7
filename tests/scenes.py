"""Synthetic scenes whose right answers are known: boxes and cylinders seen by depth cameras."""

from __future__ import annotations

import numpy as np
import open3d as o3d

from services.detection.cloud import ViewCloud
from services.detection.raycast import look_at_viewpoints, multi_view_cloud

# Two cameras 53 degrees apart (the paper's stereo set-up), 30 degrees above the object.
STEREO_AZIMUTHS = [-26.5, 26.5]


def box_mesh(size: tuple[float, float, float]) -> o3d.geometry.TriangleMesh:
    """Axis-aligned box centred on the origin in x and y, standing on z = 0."""
    sx, sy, sz = size
    mesh = o3d.geometry.TriangleMesh.create_box(sx, sy, sz)
    mesh.translate([-sx / 2, -sy / 2, 0.0])
    return mesh


def cylinder_mesh(radius: float, height: float) -> o3d.geometry.TriangleMesh:
    """Vertical cylinder (axis z) standing on z = 0."""
    mesh = o3d.geometry.TriangleMesh.create_cylinder(radius, height, resolution=180, split=8)
    mesh.translate([0.0, 0.0, height / 2])
    return mesh


def stereo_cloud(
    mesh: o3d.geometry.TriangleMesh, target: np.ndarray, distance: float = 0.6
) -> ViewCloud:
    viewpoints = look_at_viewpoints(target, distance, STEREO_AZIMUTHS, 30.0)
    return multi_view_cloud([mesh], viewpoints, target)


def dense_surface(
    mesh: o3d.geometry.TriangleMesh, count: int = 200_000, viewpoints: np.ndarray | None = None
) -> np.ndarray:
    """Ground-truth surface samples; with viewpoints, only the triangles facing one of them
    (what the cameras see of a convex object)."""
    v = np.asarray(mesh.vertices)
    tri = v[np.asarray(mesh.triangles)]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    rng = np.random.default_rng(1)
    pick = rng.choice(len(tri), size=count, p=area / area.sum())
    a, b = rng.random((2, count, 1))
    flip = (a + b) > 1
    a, b = np.where(flip, 1 - a, a), np.where(flip, 1 - b, b)
    t = tri[pick]
    pts = t[:, 0] + a * (t[:, 1] - t[:, 0]) + b * (t[:, 2] - t[:, 0])
    if viewpoints is None:
        return pts
    normal = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    seen = np.zeros(len(pts), dtype=bool)
    for eye in viewpoints:
        seen |= np.einsum("ij,ij->i", eye - pts, normal) > 0
    return pts[seen]


def to_hand_frame(points: np.ndarray, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    return (points - position) @ rotation


def tilted_about_x(normal_deg: float) -> np.ndarray:
    """Rotation about x by normal_deg: the floor's normal tips toward -y."""
    return o3d.geometry.get_rotation_matrix_from_xyz([np.radians(normal_deg), 0.0, 0.0])


def floor_scene(tilt_deg: float = 0.0, objects: bool = True) -> tuple[ViewCloud, np.ndarray]:
    """A 40 x 40 cm floor 1 cm thick, its top through the origin, with a box and a cylinder on
    it (unless ``objects`` is False), all tilted about x; returns the cloud and the floor's
    true normal (the floor is {x : normal . x = 0})."""
    meshes = [box_mesh((0.4, 0.4, 0.01)).translate([0.0, 0.0, -0.01])]
    if objects:
        meshes.append(box_mesh((0.05, 0.07, 0.04)).translate([-0.08, 0.02, 0.0]))
        meshes.append(cylinder_mesh(0.03, 0.10).translate([0.09, -0.03, 0.0]))
    rot = tilted_about_x(tilt_deg)
    meshes = [m.rotate(rot, center=(0.0, 0.0, 0.0)) for m in meshes]
    target = np.zeros(3)
    viewpoints = look_at_viewpoints(target, 0.8, STEREO_AZIMUTHS, 50.0)
    return multi_view_cloud(meshes, viewpoints, target), rot[:, 2]


# -- depth images: a table with two boxes, a floor and a pillar beyond the table ------------

TABLE_BOXES = {  # name: (centre x, centre y, size x, size y, height), standing on z = 0
    "tall_box": (0.06, -0.04, 0.06, 0.04, 0.10),
    "cube": (-0.08, 0.07, 0.05, 0.05, 0.06),
}
INTRINSICS = (300.0, 300.0, 159.5, 119.5)  # fx, fy, cx, cy of a 320 x 240 camera
IMAGE_SIZE = (240, 320)  # height, width


def _placed_box(x: float, y: float, z0: float, sx: float, sy: float, sz: float):
    mesh = box_mesh((sx, sy, sz))
    mesh.translate([x, y, z0])
    return mesh


def table_scene() -> dict[str, o3d.geometry.TriangleMesh]:
    """An 80 x 60 cm table top at z = 0 (2 cm thick) on a floor 70 cm below, two boxes on it
    (TABLE_BOXES) and a pillar standing on the floor beyond the table, rising 40 cm above it."""
    meshes = {"table": _placed_box(0.0, 0.0, -0.02, 0.80, 0.60, 0.02)}
    meshes["floor"] = _placed_box(0.0, 0.0, -0.72, 4.0, 4.0, 0.02)
    meshes["pillar"] = _placed_box(-0.47, 0.0, -0.70, 0.10, 0.30, 1.10)
    for name, (x, y, sx, sy, h) in TABLE_BOXES.items():
        meshes[name] = _placed_box(x, y, 0.0, sx, sy, h)
    return meshes


def look_at_pose(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """T_world_camera of an optical frame (+x right, +y down, +z forward) at ``eye`` looking at
    ``target`` with the world's z up."""
    z = np.asarray(target, dtype=np.float64) - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    t = np.eye(4)
    t[:3, :3] = np.stack([x, y, z], axis=1)
    t[:3, 3] = eye
    return t


def table_cameras() -> list[np.ndarray]:
    """Two cameras 0.6 m from the table's centre, 55 degrees up, 70 degrees apart."""
    target = np.array([0.0, 0.0, 0.03])
    eyes = look_at_viewpoints(target, 0.6, [0.0, 70.0], 55.0)
    return [look_at_pose(e, target) for e in eyes]


def render_depth(
    meshes: dict[str, o3d.geometry.TriangleMesh],
    camera_pose: np.ndarray,
    intrinsics: tuple[float, float, float, float] = INTRINSICS,
    size: tuple[int, int] = IMAGE_SIZE,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(depth (H, W) float metres along the optical axis, 0 where nothing was hit; the world
    points hit (H, W, 3), NaN where none; the name index hit (H, W), -1 where none)."""
    scene = o3d.t.geometry.RaycastingScene()
    ids = {}
    for name, mesh in meshes.items():
        ids[scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))] = name
    fx, fy, cx, cy = intrinsics
    h, w = size
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    # Directions with unit optical-axis component, so that t_hit is the depth itself.
    d_cam = np.stack([(u - cx) / fx, (v - cy) / fy, np.ones_like(u)], axis=-1)
    d = d_cam @ camera_pose[:3, :3].T
    o = np.broadcast_to(camera_pose[:3, 3], d.shape)
    rays = o3d.core.Tensor(np.concatenate([o, d], axis=-1).astype(np.float32))
    hit = scene.cast_rays(rays)
    t = hit["t_hit"].numpy().astype(np.float64)
    geometry = hit["geometry_ids"].numpy().astype(np.int64)
    ok = np.isfinite(t)
    depth = np.where(ok, t, 0.0)
    points = np.where(ok[..., None], o + t[..., None] * d, np.nan)
    names = list(meshes)
    which = np.full(t.shape, -1, dtype=np.int64)
    which[ok] = [names.index(ids[g]) for g in geometry[ok]]
    return depth, points, which
