"""Vectorized collision tests: spheres against the voxelized cloud, boxes and each other.

The cloud obstacle is the paper's: the cloud voxelized at ``voxel_size`` (2 cm; one point per
occupied voxel, the centroid of its points, as PCL's VoxelGrid and open3d's voxel_down_sample
make it) and a cube of that edge, axis-aligned, centred on each voxelized point. Centroids
rather than cell centres: the cube then stands on the surface it came from, 1 cm proud of it
all round, whatever the grid's alignment (a cell centre can sit 1 cm off the surface, and
decide by luck whether a point beside a finger pad is in the closing region or not). A sphere
collides with a cube when their exact distance (sphere centre to box) is at most the radius.

Queries run in two phases, both vectorized over all spheres of all configurations at once:

1. A broad phase from a Euclidean distance transform of the occupancy grid: for a sphere at c
   in cell k, every cube is at least EDT(k) - |c - centre(k)| - 2 h sqrt(3) away (h = half the
   voxel; a centroid lies within h sqrt(3) of its cell centre, a cube corner within h sqrt(3)
   of its centroid), so spheres farther than their radius from that bound are free, with one
   gather.
2. The spheres left get their K nearest voxel centres from a KD-tree (scipy cKDTree) and an
   exact sphere-cube test; a voxel inside the grasp's closing region (gripper.closing_region)
   is skipped for the spheres of that grasp. If all K neighbours are in reach and none hit,
   the sphere is re-tested against every voxel in reach.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import distance_transform_edt
from scipy.spatial import cKDTree

_SQRT3 = float(np.sqrt(3.0))
_K = 8
_MAX_GRID_CELLS = 8_000_000


def distance_to_boxes_sq(c: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Squared distance from points (M, 3) to axis-aligned boxes (B, 3): (M, B)."""
    d = np.maximum(np.maximum(lo[None] - c[:, None], c[:, None] - hi[None]), 0.0)
    return np.einsum("mbi,mbi->mb", d, d)


def spheres_hit_boxes(
    centres: np.ndarray, radii: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """(M,) True where a sphere touches any of the axis-aligned boxes (lo, hi: (B, 3))."""
    hit = np.zeros(len(centres), dtype=bool)
    if len(lo) == 0 or len(centres) == 0:
        return hit
    # broad phase: the boxes' union bounding box
    d = np.maximum(np.maximum(lo.min(0) - centres, centres - hi.max(0)), 0.0)
    near = np.flatnonzero(np.einsum("mi,mi->m", d, d) <= radii**2)
    if len(near):
        d2 = distance_to_boxes_sq(centres[near], lo, hi)
        hit[near] = (d2 <= radii[near, None] ** 2).any(axis=1)
    return hit


def spheres_hit_spheres(
    centres: np.ndarray, radii: np.ndarray, other_c: np.ndarray, other_r: np.ndarray
) -> np.ndarray:
    hit = np.zeros(len(centres), dtype=bool)
    if len(other_c) == 0 or len(centres) == 0:
        return hit
    d = centres[:, None, :] - other_c[None]
    d2 = np.einsum("mki,mki->mk", d, d)
    return (d2 <= (radii[:, None] + other_r[None]) ** 2).any(axis=1)


@dataclass(frozen=True)
class ClosingRegions:
    """Per grasp: tool frame (rotation, origin) and one box (lo, hi) in that frame."""

    rotations: np.ndarray  # (G, 3, 3)
    positions: np.ndarray  # (G, 3)
    lo: np.ndarray  # (3,)
    hi: np.ndarray  # (3,)

    def contains(self, points: np.ndarray, grasp: np.ndarray) -> np.ndarray:
        """points (M, 3) in base frame, grasp (M,) index (-1: none) -> (M,) bool."""
        inside = np.zeros(len(points), dtype=bool)
        idx = np.flatnonzero(grasp >= 0)
        if len(idx) == 0:
            return inside
        g = grasp[idx]
        local = np.einsum("mji,mj->mi", self.rotations[g], points[idx] - self.positions[g])
        inside[idx] = np.all((local >= self.lo) & (local <= self.hi), axis=1)
        return inside


class VoxelObstacles:
    """The cloud as cubes on a voxel grid, with the two-phase sphere query of the module."""

    def __init__(self, points: np.ndarray, voxel_size: float = 0.02) -> None:
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        self.voxel_size = vs = float(voxel_size)
        self.half = 0.5 * vs
        if len(pts) == 0:
            self.centres = np.zeros((0, 3))
            self.tree = None
            self.edt = None
            return
        keys, inverse = np.unique(np.floor(pts / vs).astype(np.int64), axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        count = np.bincount(inverse, minlength=len(keys)).astype(np.float64)
        self.centres = (
            np.stack(
                [np.bincount(inverse, weights=pts[:, i], minlength=len(keys)) for i in range(3)], 1
            )
            / count[:, None]
        )
        self.tree = cKDTree(self.centres)
        self.lo_key = keys.min(axis=0)
        dims = keys.max(axis=0) - self.lo_key + 1
        if int(np.prod(dims)) > _MAX_GRID_CELLS:
            self.edt = None  # a sparse, far-flung cloud: every sphere goes to the KD-tree
            return
        occ = np.zeros(dims, dtype=bool)
        occ[tuple((keys - self.lo_key).T)] = True
        self.edt = distance_transform_edt(~occ) * vs
        self.dims = dims

    def __len__(self) -> int:
        return len(self.centres)

    def _lower_bound(self, c: np.ndarray) -> np.ndarray:
        """A lower bound on the distance from each point to any cube."""
        if self.edt is None:
            return np.zeros(len(c))
        k = np.floor(c / self.voxel_size).astype(np.int64) - self.lo_key
        k = np.clip(k, 0, self.dims - 1)
        centre = (k + self.lo_key + 0.5) * self.voxel_size
        delta = np.sqrt(np.einsum("mi,mi->m", c - centre, c - centre))
        return self.edt[k[:, 0], k[:, 1], k[:, 2]] - delta - 2.0 * self.half * _SQRT3

    def hits(
        self,
        centres: np.ndarray,
        radii: np.ndarray,
        grasp: np.ndarray | None = None,
        regions: ClosingRegions | None = None,
    ) -> np.ndarray:
        """(M,) True where a sphere touches a cube (cubes in its grasp's closing region skipped).

        ``grasp`` (M,) indexes ``regions`` per sphere; -1 or None: skip nothing.
        """
        m = len(centres)
        hit = np.zeros(m, dtype=bool)
        if self.tree is None or m == 0:
            return hit
        if grasp is None or regions is None:
            grasp = np.full(m, -1, dtype=np.int64)
            regions = None
        near = np.flatnonzero(self._lower_bound(centres) <= radii)
        if len(near) == 0:
            return hit
        c, r, g = centres[near], radii[near], grasp[near]
        reach = float(r.max()) + self.half * _SQRT3
        dist, idx = self.tree.query(c, k=_K, distance_upper_bound=reach)
        found = idx < len(self.centres)
        rows, cols = np.nonzero(found)
        vox = idx[rows, cols]
        touch = self._touch(c[rows], r[rows], vox)
        if regions is not None:
            cand = np.flatnonzero(touch)
            skip = regions.contains(self.centres[vox[cand]], g[rows[cand]])
            touch[cand[skip]] = False
        hit_near = np.zeros(len(near), dtype=bool)
        hit_near[rows[touch]] = True
        # All K neighbours in reach and none hit: there may be more voxels; test them all.
        full = np.flatnonzero(found[:, -1] & ~hit_near & (dist[:, -1] <= r + self.half * _SQRT3))
        for i in full:
            vox_all = np.array(self.tree.query_ball_point(c[i], r[i] + self.half * _SQRT3))
            t = self._touch(
                np.repeat(c[i : i + 1], len(vox_all), 0), np.full(len(vox_all), r[i]), vox_all
            )
            if regions is not None and t.any():
                t &= ~regions.contains(self.centres[vox_all], np.full(len(vox_all), g[i]))
            hit_near[i] = bool(t.any())
        hit[near] = hit_near
        return hit

    def _touch(self, c: np.ndarray, r: np.ndarray, vox: np.ndarray) -> np.ndarray:
        d = np.maximum(np.abs(c - self.centres[vox]) - self.half, 0.0)
        return np.einsum("mi,mi->m", d, d) <= r * r
