"""Vectorized collision tests: spheres against the voxelized cloud, boxes and each other.

The cloud obstacle is the paper's: the cloud voxelized at ``voxel_size`` (2 cm; one point per
occupied voxel, the centroid of its points, as PCL's VoxelGrid and open3d's voxel_down_sample
make it) and a cube of that edge, axis-aligned, centred on each voxelized point. Centroids
rather than cell centres: the cube then stands on the surface it came from, 1 cm proud of it
all round, whatever the grid's alignment (a cell centre can sit 1 cm off the surface, and
decide by luck whether a point beside a finger pad is in the closing region or not). A sphere
collides with a cube when their exact distance (sphere centre to box) is at most the radius.

VoxelObstacles.hits answers "does this sphere touch a cube (outside its grasp's closing
region)?" exactly, vectorized over all spheres of all configurations at once:

1. Broad phase: the distance to the box holding every cube, then, for the spheres within
   reach of it, a Euclidean distance transform of the occupancy grid (padded by _PAD cells):
   for a sphere at c in cell k, every cube is at least EDT(k) - |c - centre(k)| - 2 h sqrt(3)
   away (h = half the voxel; a centroid lies within h sqrt(3) of its cell centre, a cube corner
   within h sqrt(3) of its centroid). Spheres farther than their radius are free.
2. The nearest voxel centroid (scipy cKDTree) decides most of the rest: farther than
   r + h sqrt(3), no cube reaches; within r + h, its cube touches (the cube holds the ball of
   radius h about its centroid) unless it lies in the grasp's closing region
   (gripper.closing_region), which is skipped for that grasp's spheres.
3. The spheres still undecided are tested exactly against every voxel within r + h sqrt(3)
   (cKDTree.sparse_distance_matrix).

hits_brute is the same test, sphere by sphere against every cube: the reference the tests
compare with. The gripper's approach sweep has its own, faster path (gripper_sweep.py).

StaticObstacles does the same for fixed boxes and spheres (the robot's body, the table and
tray) with a distance grid built once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import distance_transform_edt
from scipy.spatial import cKDTree

_SQRT3 = float(np.sqrt(3.0))
_MAX_GRID_CELLS = 8_000_000
# cells of padding round the distance transform (8 cm at 2 cm voxels: an arm sphere's reach)
_PAD = 4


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


def points_near_boxes(
    points: np.ndarray, lo: np.ndarray, hi: np.ndarray, band: float
) -> np.ndarray:
    """(P,) True where a point lies within ``band`` of any axis-aligned box (lo, hi: (B, 3))."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    near = np.zeros(len(pts), dtype=bool)
    for b_lo, b_hi in zip(lo, hi, strict=True):
        gap = np.maximum(np.maximum(b_lo - pts, pts - b_hi), 0.0)
        near |= np.einsum("pi,pi->p", gap, gap) <= band * band
    return near


def voxel_means(points: np.ndarray, size: float) -> tuple[np.ndarray, np.ndarray]:
    """The mean of the points in each occupied cell of a ``size`` grid, and the cells' integer
    keys: ((C, 3) float64, (C, 3) int64), in key order. ``points`` must not be empty."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    cell = np.floor(pts / size).astype(np.int64)
    lo = cell.min(axis=0)
    span = cell.max(axis=0) - lo + 1
    # one int64 key per cell (row-major over the cloud's cell box): a 1-D unique is many
    # times faster than np.unique(axis=0) on rows
    flat = ((cell[:, 0] - lo[0]) * span[1] + (cell[:, 1] - lo[1])) * span[2] + (cell[:, 2] - lo[2])
    keys_flat, inverse = np.unique(flat, return_inverse=True)
    inverse = inverse.reshape(-1)
    count = np.bincount(inverse, minlength=len(keys_flat)).astype(np.float64)
    means = (
        np.stack(
            [np.bincount(inverse, weights=pts[:, i], minlength=len(keys_flat)) for i in range(3)],
            1,
        )
        / count[:, None]
    )
    keys = np.stack(np.unravel_index(keys_flat, tuple(span)), 1) + lo
    return means, keys


class VoxelObstacles:
    """The cloud as cubes on a voxel grid, with the two-phase sphere query of the module."""

    def __init__(self, points: np.ndarray, voxel_size: float = 0.02) -> None:
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        self.voxel_size = vs = float(voxel_size)
        self.half = 0.5 * vs
        self.edt = None
        if len(pts) == 0:
            self.centres = np.zeros((0, 3))
            self.tree = None
            return
        self.centres, keys = voxel_means(pts, vs)
        lo = keys.min(axis=0)
        span = keys.max(axis=0) - lo + 1
        self.tree = cKDTree(self.centres)
        # every cube lies in this box: the occupied cells' box grown by half a voxel
        self.box_lo = lo * vs - self.half
        self.box_hi = (lo + span) * vs + self.half
        # distance transform over the occupied cells' box padded by _PAD cells all round, so
        # the bound is tight wherever a sphere can reach a cube
        self.lo_key = lo - _PAD
        dims = span + 2 * _PAD
        if int(np.prod(dims)) > _MAX_GRID_CELLS:
            return  # a sparse, far-flung cloud: the box bound alone
        occ = np.ones(dims, dtype=bool)
        occ[tuple((keys - self.lo_key).T)] = False
        self.edt = distance_transform_edt(occ) * vs
        self.dims = dims

    def __len__(self) -> int:
        return len(self.centres)

    def lower_bound(self, c: np.ndarray) -> np.ndarray:
        """A lower bound on the distance from each point (M, 3) to any cube."""
        d = np.maximum(np.maximum(self.box_lo - c, c - self.box_hi), 0.0)
        bound = np.sqrt(np.einsum("mi,mi->m", d, d))
        if self.edt is None:
            return bound
        k = np.floor(c / self.voxel_size).astype(np.int64) - self.lo_key
        np.clip(k, 0, self.dims - 1, out=k)
        centre = (k + self.lo_key + 0.5) * self.voxel_size
        delta = np.sqrt(np.einsum("mi,mi->m", c - centre, c - centre))
        edt = self.edt[k[:, 0], k[:, 1], k[:, 2]] - delta - 2.0 * self.half * _SQRT3
        return np.maximum(bound, edt)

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
        # the cloud's box first (cheap, and most of the arm is far above it), then the
        # distance transform for the spheres within reach of the box
        d = np.maximum(np.maximum(self.box_lo - centres, centres - self.box_hi), 0.0)
        near = np.flatnonzero(np.einsum("mi,mi->m", d, d) <= radii * radii)
        if len(near) and self.edt is not None:
            near = near[self.lower_bound(centres[near]) <= radii[near]]
        if len(near) == 0:
            return hit
        c, r, g = centres[near], radii[near], grasp[near]
        # The nearest centroid decides most spheres: farther than r + h sqrt(3), no cube can
        # reach; within r + h (the cube holds the ball of radius h around it), its cube hits,
        # unless it is left out for the grasp. The rest get every voxel in reach.
        far = r + self.half * _SQRT3
        dist, idx = self.tree.query(c, k=1, distance_upper_bound=float(far.max()))
        found = np.flatnonzero(dist <= far)
        sure = found[dist[found] <= r[found] + self.half]
        if regions is not None and len(sure):
            sure = sure[~regions.contains(self.centres[idx[sure]], g[sure])]
        hit_near = np.zeros(len(near), dtype=bool)
        hit_near[sure] = True
        rest = found[~hit_near[found]]
        if len(rest):
            hit_near[rest] = self._hits_all(c[rest], r[rest], g[rest], regions)
        hit[near] = hit_near
        return hit

    def _hits_all(self, c, r, g, regions) -> np.ndarray:
        """Exact test of each sphere against every voxel within r + h sqrt(3) of its centre."""
        pairs = cKDTree(c).sparse_distance_matrix(
            self.tree, float(r.max()) + self.half * _SQRT3, output_type="ndarray"
        )
        si, vi = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64)
        touch = self._touch(c[si], r[si], vi)
        si, vi = si[touch], vi[touch]
        if regions is not None and len(si):
            keep = ~regions.contains(self.centres[vi], g[si])
            si = si[keep]
        out = np.zeros(len(c), dtype=bool)
        out[si] = True
        return out

    def _touch(self, c: np.ndarray, r: np.ndarray, vox: np.ndarray) -> np.ndarray:
        d = np.maximum(np.abs(c - self.centres[vox]) - self.half, 0.0)
        return np.einsum("mi,mi->m", d, d) <= r * r

    def hits_brute(
        self,
        centres: np.ndarray,
        radii: np.ndarray,
        grasp: np.ndarray | None = None,
        regions: ClosingRegions | None = None,
    ) -> np.ndarray:
        """The same answer as ``hits`` by testing every sphere against every cube (slow; the
        reference the tests compare the fast paths with)."""
        out = np.zeros(len(centres), dtype=bool)
        for i, (c, r) in enumerate(zip(centres, radii, strict=True)):
            if len(self.centres) == 0:
                break
            d = np.maximum(np.abs(c - self.centres) - self.half, 0.0)
            touch = np.einsum("mi,mi->m", d, d) <= r * r
            if regions is not None and grasp is not None and grasp[i] >= 0 and touch.any():
                touch &= ~regions.contains(self.centres, np.full(len(touch), grasp[i]))
            out[i] = touch.any()
        return out


class StaticObstacles:
    """Fixed axis-aligned boxes and spheres (the robot's body, the table and tray) with their
    distance function sampled on a grid, for many sphere queries per call.

    f(x) = min(distance from x to each box, |x - c_k| - r_k for each sphere) is 1-Lipschitz,
    and a sphere (c, r) hits some shape exactly when f(c) <= r. A query in a grid cell with
    centre x_C therefore hits when f(x_C) + e <= r and misses when f(x_C) - e > r (e = the
    cell's half diagonal); only the spheres in between, or outside the grid and within reach
    of the shapes' bounding box, get the exact tests (spheres_hit_boxes, spheres_hit_spheres).
    """

    def __init__(
        self,
        box_lo: np.ndarray,
        box_hi: np.ndarray,
        sphere_centres: np.ndarray | None = None,
        sphere_radii: np.ndarray | None = None,
        pad: float = 0.15,
        cell: float = 0.02,
    ) -> None:
        self.box_lo = np.asarray(box_lo, dtype=np.float64).reshape(-1, 3)
        self.box_hi = np.asarray(box_hi, dtype=np.float64).reshape(-1, 3)
        self.sphere_centres = (
            np.zeros((0, 3)) if sphere_centres is None else np.asarray(sphere_centres, float)
        )
        self.sphere_radii = np.zeros(0) if sphere_radii is None else np.asarray(sphere_radii, float)
        self.cell = float(cell)
        self.half_diagonal = 0.5 * self.cell * _SQRT3
        lows = [self.box_lo, self.sphere_centres - self.sphere_radii[:, None]]
        highs = [self.box_hi, self.sphere_centres + self.sphere_radii[:, None]]
        lows, highs = np.concatenate(lows), np.concatenate(highs)
        self.empty = len(lows) == 0
        if self.empty:
            return
        self.bound_lo, self.bound_hi = lows.min(axis=0), highs.max(axis=0)
        self.lo = self.bound_lo - pad
        self.dims = np.ceil((self.bound_hi + pad - self.lo) / self.cell).astype(np.int64)
        axes = [self.lo[i] + (np.arange(self.dims[i]) + 0.5) * self.cell for i in range(3)]
        shape = tuple(self.dims)
        # both distances separate by axis: squared per-axis terms on the three axes, summed
        # by broadcasting
        box2 = np.full(shape, np.inf)
        for lo_k, hi_k in zip(self.box_lo, self.box_hi, strict=True):
            d = [
                np.maximum(np.maximum(lo_k[i] - axes[i], axes[i] - hi_k[i]), 0.0) ** 2
                for i in range(3)
            ]
            np.minimum(
                box2, d[0][:, None, None] + d[1][None, :, None] + d[2][None, None, :], out=box2
            )
        f = np.sqrt(box2)
        for c, r in zip(self.sphere_centres, self.sphere_radii, strict=True):
            d = [(axes[i] - c[i]) ** 2 for i in range(3)]
            dist = np.sqrt(d[0][:, None, None] + d[1][None, :, None] + d[2][None, None, :]) - r
            np.minimum(f, dist, out=f)
        self.dist = f
        self.flat_dist = f.reshape(-1)
        self.strides = np.array([self.dims[1] * self.dims[2], self.dims[2], 1], dtype=np.int64)
        self.pad = float(pad)

    def hits(self, centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """(M,) True where a sphere touches a box or a sphere (exactly as the direct tests)."""
        m = len(centres)
        hit = np.zeros(m, dtype=bool)
        if self.empty or m == 0:
            return hit
        k = np.floor((centres - self.lo) * (1.0 / self.cell)).astype(np.int64)
        e = self.half_diagonal + 1e-9
        if float(radii.max()) < self.pad:
            # No inside test needed: a sphere outside the grid is at least pad from every
            # shape, so it is clear, and the edge cell it is clipped to (its centre at least
            # pad - cell / 2 > r - e from the shapes) says clear or undecided, never a hit.
            np.clip(k, 0, self.dims - 1, out=k)
            f = self.flat_dist[k @ self.strides]
            hit[f + e <= radii] = True
            exact = np.flatnonzero((f + e > radii) & (f - e <= radii))
        else:
            inside = np.all((k >= 0) & (k < self.dims), axis=1)
            idx = np.flatnonzero(inside)
            f = self.flat_dist[k[idx] @ self.strides]
            r = radii[idx]
            hit[idx[f + e <= r]] = True
            exact = idx[(f + e > r) & (f - e <= r)]
            out = np.flatnonzero(~inside)
            if len(out):
                d = np.maximum(
                    np.maximum(self.bound_lo - centres[out], centres[out] - self.bound_hi), 0.0
                )
                exact = np.concatenate([exact, out[np.einsum("mi,mi->m", d, d) <= radii[out] ** 2]])
        if len(exact):
            c, r = centres[exact], radii[exact]
            hit[exact] = spheres_hit_boxes(c, r, self.box_lo, self.box_hi) | spheres_hit_spheres(
                c, r, self.sphere_centres, self.sphere_radii
            )
        return hit
