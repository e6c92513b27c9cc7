"""Which parts of space the cameras observed: the unobserved volume U of section III-C.

A point is unobserved when it is occluded from every viewpoint: for each camera it lies behind
the surface that camera saw along the same ray (or outside everything the camera imaged). Each
camera's observations become a z-buffer over a virtual pinhole image aimed at the points it saw,
so one lookup per query and camera answers the question without casting rays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspd.schema.transforms import orthonormal_basis_from_axis


@dataclass(frozen=True)
class DepthMap:
    origin: np.ndarray  # (3,) camera position
    world_to_camera: np.ndarray  # (3, 3) rows: camera x (right), y (down), z (forward)
    tan_min: np.ndarray  # (2,) smallest tangent coordinates covered by the image
    inv_pixel: float  # pixels per unit of tangent
    width: int
    height: int
    depth: (
        np.ndarray
    )  # (height * width,) float32 forward distance of the nearest surface; inf = none

    @classmethod
    def from_points(
        cls,
        origin: np.ndarray,
        points: np.ndarray,
        pixel_size: float,
        margin_deg: float = 10.0,
        max_side: int = 2048,
    ) -> DepthMap | None:
        rel = points - origin
        dist = np.linalg.norm(rel, axis=1)
        keep = dist > 1e-9
        if not keep.any():
            return None
        axis = (rel[keep] / dist[keep, None]).mean(axis=0)
        axis /= np.linalg.norm(axis)
        basis = orthonormal_basis_from_axis(axis[None])[0]  # columns u, v, axis
        rot = basis.T
        cam = rel[keep] @ rot.T
        front = cam[:, 2] > 1e-6
        cam = cam[front]
        if len(cam) == 0:
            return None
        tan = cam[:, :2] / cam[:, 2:3]
        margin = np.tan(np.radians(margin_deg))
        lo = tan.min(axis=0) - margin
        hi = tan.max(axis=0) + margin
        inv_pixel = float(np.median(cam[:, 2]) / pixel_size)
        inv_pixel = min(inv_pixel, max_side / float((hi - lo).max()))
        w, h = (np.ceil((hi - lo) * inv_pixel).astype(int) + 1).tolist()
        pix = np.floor((tan - lo) * inv_pixel).astype(np.int64)
        flat = pix[:, 1] * w + pix[:, 0]
        depth = np.full(w * h, np.inf, dtype=np.float32)
        np.minimum.at(depth, flat, cam[:, 2].astype(np.float32))
        depth = _fill_single_holes(depth.reshape(h, w)).reshape(-1)
        return cls(origin, rot, lo, inv_pixel, w, h, depth)

    def hidden(self, queries: np.ndarray, tolerance: float) -> np.ndarray:
        """True where the camera did not observe the query point (behind its surface, behind
        the camera, or outside its image)."""
        q = np.asarray(queries, dtype=np.float64).reshape(-1, 3)
        cam = (q - self.origin) @ self.world_to_camera.T
        return self._hidden_camera(
            *(np.ascontiguousarray(cam[:, i], dtype=np.float32) for i in range(3)), tolerance
        ).reshape(np.shape(queries)[:-1])

    def hidden_grid(
        self,
        positions: np.ndarray,
        rotations: np.ndarray,
        steps: tuple[np.ndarray, np.ndarray, np.ndarray],
        tolerance: float,
    ) -> np.ndarray:
        """``hidden`` for the lattice position + R @ (s0[i], s1[j], s2[k]) of every frame:
        (N, 3), (N, 3, 3) and three 1-D step arrays -> (N, len(s0), len(s1), len(s2)).

        The lattice is affine in its indices, so its camera coordinates are three broadcast
        sums per coordinate rather than an N x G^3 x 3 matrix product.
        """
        rot_cam = np.einsum("ij,njk->nik", self.world_to_camera, rotations).astype(np.float32)
        t_cam = ((positions - self.origin) @ self.world_to_camera.T).astype(np.float32)
        s0, s1, s2 = (np.asarray(s, dtype=np.float32) for s in steps)
        coords = []
        for c in range(3):
            plane = (t_cam[:, c, None] + rot_cam[:, c, 0, None] * s0)[:, :, None]
            plane = plane + (rot_cam[:, c, 1, None] * s1)[:, None, :]
            coords.append(plane[..., None] + (rot_cam[:, c, 2, None] * s2)[:, None, None, :])
        return self._hidden_camera(*coords, tolerance)

    def _hidden_camera(
        self, x: np.ndarray, y: np.ndarray, z: np.ndarray, tolerance: float
    ) -> np.ndarray:
        front = z > 1e-6
        inv_z = np.float32(self.inv_pixel) / np.where(front, z, np.float32(1.0))
        px = x * inv_z
        px -= np.float32(self.tan_min[0] * self.inv_pixel)
        py = y * inv_z
        py -= np.float32(self.tan_min[1] * self.inv_pixel)
        inside = front & (px >= 0) & (px < self.width) & (py >= 0) & (py < self.height)
        ix = np.clip(px, 0, self.width - 1).astype(np.int32)
        iy = np.clip(py, 0, self.height - 1).astype(np.int32)
        flat = iy * np.int32(self.width) + ix
        return ~inside | (z > np.take(self.depth, flat) + np.float32(tolerance))


def _fill_single_holes(depth: np.ndarray) -> np.ndarray:
    """Fill empty pixels that touch observed ones with the farthest neighbouring depth, so the
    sampling gaps of a sparse cloud do not read as free rays, without growing any occluder."""
    h, w = depth.shape
    finite = np.where(np.isfinite(depth), depth, -np.inf)
    padded = np.pad(finite, 1, constant_values=-np.inf)
    neigh = np.full((h, w), -np.inf, dtype=depth.dtype)
    for dy in range(3):
        for dx in range(3):
            np.maximum(neigh, padded[dy : dy + h, dx : dx + w], out=neigh)
    holes = ~np.isfinite(depth) & np.isfinite(neigh)
    out = depth.copy()
    out[holes] = neigh[holes]
    return out


class VisibilityModel:
    """The observed space of all cameras of a cloud."""

    def __init__(self, maps: list[DepthMap | None], tolerance: float) -> None:
        self.maps = maps
        self.tolerance = tolerance

    @classmethod
    def from_cloud(
        cls,
        points: np.ndarray,
        seen_by: np.ndarray,
        viewpoints: np.ndarray,
        pixel_size: float = 0.003,
        tolerance: float = 0.003,
    ) -> VisibilityModel:
        maps = [
            DepthMap.from_points(viewpoints[v], points[seen_by[:, v]], pixel_size)
            if seen_by[:, v].any()
            else None
            for v in range(len(viewpoints))
        ]
        return cls(maps, tolerance)

    def unobserved_grid(
        self,
        positions: np.ndarray,
        rotations: np.ndarray,
        steps: tuple[np.ndarray, np.ndarray, np.ndarray],
    ) -> np.ndarray:
        """``unobserved`` on a lattice in each frame (see DepthMap.hidden_grid)."""
        shape = (len(positions), *(len(s) for s in steps))
        result = np.ones(shape, dtype=bool)
        for m in self.maps:
            if m is not None:
                result &= m.hidden_grid(positions, rotations, steps, self.tolerance)
        return result

    def unobserved(self, queries: np.ndarray) -> np.ndarray:
        """(..., 3) world points -> (...) bool, True where no camera observed the point."""
        result = np.ones(queries.shape[:-1], dtype=bool)
        for m in self.maps:
            if m is not None:
                result &= m.hidden(queries, self.tolerance)
        return result
