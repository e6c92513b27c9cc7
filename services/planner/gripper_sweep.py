"""The gripper's whole straight approach tested against the cloud and the scene at once.

The exact test (collision.py) is: gripper sphere s, placed at the grasp pose moved back along
the tool z axis by each approach sample b_t, collides with a cloud cube (edge 2h, axis-aligned
in the base frame, centred on voxel centroid x) when the box distance from the sphere centre
to the cube is at most r_s + margin; cubes whose centroid lies in the grasp's closing region
are left out. GripperSweep gives the same answer with far less work:

1. In the tool frame the swept gripper is fixed: the sphere centres c_s - b_t e_z. A grid of
   ``cell``-sized cells over it holds D(C) = min over s, t of |c_s - b_t e_z - x_C| - r_s at
   each cell centre x_C (built once per set of samples; gripper spheres sharing an axis
   parallel to z are handled together, so this takes a fraction of a second).
2. Per grasp, the voxel centroids near it are brought into the tool frame (one 3 x 3 product
   each) and looked up. With e = cell sqrt(3) / 2 (a point is within e of its cell's centre)
   and the cube lying between the balls of radius h and h sqrt(3) about its centroid:
   D - e > h sqrt(3) + margin: no sphere at no sample reaches the cube (clear);
   D + e <= h + margin: some sphere at some sample reaches it (a hit);
   otherwise the pair is tested exactly, sphere by sphere over the samples whose centres are
   within r_s + margin + h sqrt(3) of the centroid, with the exact box distance of
   collision.py, in the base frame.
   Both shortcuts follow from the triangle inequality, so the answer is the exact test's,
   whatever the pose; tests/test_planner_collision.py compares them on random poses.
3. The table and tray boxes: a (grasp, box) pair is tested sphere by sphere only where the
   box meets the swept gripper's bounding box.
"""

from __future__ import annotations

import numpy as np

from services.planner.collision import VoxelObstacles
from services.planner.collision_model import SphereSet

_SQRT3 = float(np.sqrt(3.0))
# Grid cell (m): the undecided band around the swept gripper is 2 e + (sqrt(3) - 1) h thick
# (1.6 cm at 2.5 mm and 2 cm voxels); finer cells shrink it little and cost memory and time.
CELL = 0.0025
# Slack on the grid's shortcuts for the float32 storage of D (metres).
_EPS = 1e-6
# (grasp, voxel) pairs transformed per chunk.
_CHUNK = 1_000_000
# Allowance (m) on the float32 screen of (grasp, voxel) pairs against the grid's box.
_SCREEN_SLACK = 1e-4


class GripperSweep:
    """Distance grid of one gripper sphere set swept back along the tool z by ``back``."""

    def __init__(
        self, spheres: SphereSet, back: np.ndarray, reach: float, cell: float = CELL
    ) -> None:
        """``back``: (T,) approach samples (m, 0 = at the grasp); ``reach``: the largest
        h sqrt(3) + margin the grid must answer for (beyond it, everything is clear)."""
        self.centres = np.asarray(spheres.centres, dtype=np.float64)
        self.radii = np.asarray(spheres.radii, dtype=np.float64)
        self.back = np.asarray(back, dtype=np.float64)
        self.reach = float(reach)
        self.cell = float(cell)
        pad = self.reach + 2.0 * cell
        low = self.centres - self.radii[:, None]
        high = self.centres + self.radii[:, None]
        low[:, 2] -= self.back.max()
        high[:, 2] -= self.back.min()
        self.lo = low.min(axis=0) - pad
        self.dims = np.ceil((high.max(axis=0) + pad - self.lo) / cell).astype(np.int64)
        self.dist = self._distance_grid().astype(np.float32)

    def _distance_grid(self) -> np.ndarray:
        axes = [self.lo[i] + (np.arange(self.dims[i]) + 0.5) * self.cell for i in range(3)]
        out = np.full(tuple(self.dims), np.inf)
        # spheres on one line parallel to z with one radius: one 1-D distance to their swept
        # centres, then one pass over the grid
        key = np.round(np.c_[self.centres[:, :2], self.radii] * 1e9).astype(np.int64)
        _, group = np.unique(key, axis=0, return_inverse=True)
        for g in range(group.max() + 1):
            members = np.flatnonzero(group.reshape(-1) == g)
            cx, cy = self.centres[members[0], :2]
            r = self.radii[members[0]]
            zs = (self.centres[members, 2][:, None] - self.back[None, :]).reshape(-1)
            dz = np.abs(axes[2][:, None] - zs[None, :]).min(axis=1)
            rho2 = (axes[0][:, None] - cx) ** 2 + (axes[1][None, :] - cy) ** 2
            d = np.sqrt(rho2[:, :, None] + dz[None, None, :] ** 2) - r
            np.minimum(out, d, out=out)
        return out

    def clear(
        self,
        obstacles: VoxelObstacles,
        rot: np.ndarray,
        pos: np.ndarray,
        region_lo: np.ndarray,
        region_hi: np.ndarray,
        margin: float,
        scene_lo: np.ndarray,
        scene_hi: np.ndarray,
    ) -> np.ndarray:
        """(G,) True where the swept gripper of grasp g (tool rotations (G, 3, 3), positions
        (G, 3), base frame) touches neither the cloud cubes outside its closing region
        (region_lo, region_hi: tool frame) nor the scene boxes (B, 3)."""
        g_count = len(pos)
        hit = np.zeros(g_count, dtype=bool)
        if g_count == 0:
            return ~hit
        h = obstacles.half
        if h * _SQRT3 + margin > self.reach + 1e-12:
            raise ValueError("the sweep grid was built for a smaller voxel or margin")
        placed = np.einsum("cij,sj->csi", rot, self.centres)  # R c_s, (G, S, 3)
        approach = rot[:, :, 2]
        radii = self.radii + margin
        hit |= self._scene_hits(placed, pos, approach, radii, scene_lo, scene_hi)
        if len(obstacles) and not hit.all():
            hit |= self._cloud_hits(
                obstacles, rot, pos, placed, approach, region_lo, region_hi, margin, ~hit
            )
        return ~hit

    # -- the table and tray ---------------------------------------------------------------------

    def _scene_hits(self, placed, pos, approach, radii, lo, hi) -> np.ndarray:
        g_count = len(placed)
        hit = np.zeros(g_count, dtype=bool)
        if len(lo) == 0:
            return hit
        b_max, b_min = self.back.max(), self.back.min()
        # per sphere, the box its samples span, grown by its radius
        start = placed + pos[:, None, :]
        a = approach[:, None, :]
        s_lo = np.minimum(start - b_max * a, start - b_min * a) - radii[None, :, None]
        s_hi = np.maximum(start - b_max * a, start - b_min * a) + radii[None, :, None]
        g_lo, g_hi = s_lo.min(axis=1), s_hi.max(axis=1)
        over = np.all((g_lo[:, None] <= hi[None]) & (g_hi[:, None] >= lo[None]), axis=2)
        gi, bi = np.nonzero(over)  # (grasp, box) pairs worth a closer look
        if len(gi) == 0:
            return hit
        near = np.all((s_lo[gi] <= hi[bi, None]) & (s_hi[gi] >= lo[bi, None]), axis=2)
        pair, si = np.nonzero(near)
        if len(pair) == 0:
            return hit
        g, b = gi[pair], bi[pair]
        # the exact sphere-box test at every sample, as collision.spheres_hit_boxes does it,
        # on centres placed as collision.py places them: R c_s + (p - b_t a)
        shifted = pos[g][:, None, :] - self.back[None, :, None] * approach[g][:, None, :]
        c = placed[g, si][:, None, :] + shifted
        d = np.maximum(np.maximum(lo[b][:, None] - c, c - hi[b][:, None]), 0.0)
        touch = (np.einsum("mti,mti->mt", d, d) <= radii[si][:, None] ** 2).any(axis=1)
        hit[g[touch]] = True
        return hit

    # -- the cloud ------------------------------------------------------------------------------

    def _cloud_hits(
        self, obstacles, rot, pos, placed, approach, region_lo, region_hi, margin, todo
    ) -> np.ndarray:
        g_count = len(pos)
        hit = np.zeros(g_count, dtype=bool)
        h = obstacles.half
        e = 0.5 * self.cell * _SQRT3
        clear_above = h * _SQRT3 + margin + e + _EPS
        hit_below = h + margin - e - _EPS
        vox = obstacles.centres
        # voxels inside the union of the grasps' grid boxes (base frame), then per grasp
        corners = self.lo + np.stack(
            np.meshgrid(*[[0.0, d * self.cell] for d in self.dims], indexing="ij"), -1
        ).reshape(-1, 3)
        world = np.einsum("gij,kj->gki", rot, corners) + pos[:, None, :]
        w_lo, w_hi = world.min(axis=1), world.max(axis=1)
        gidx = np.flatnonzero(todo)
        inside = np.all((vox >= w_lo[gidx].min(0)) & (vox <= w_hi[gidx].max(0)), axis=1)
        vi_all = np.flatnonzero(inside)
        if len(vi_all) == 0:
            return hit
        x_all = vox[vi_all]
        # the (grasp, voxel) screen runs in float32 (half the memory traffic) with a 0.1 mm
        # allowance; the pairs it keeps get their coordinates again in float64
        xt32 = np.ascontiguousarray(x_all.T, dtype=np.float32)  # (3, V)
        grid_lo32 = (self.lo - _SCREEN_SLACK).astype(np.float32)
        grid_hi32 = (self.lo + self.dims * self.cell + _SCREEN_SLACK).astype(np.float32)
        pair_g, pair_v, pair_x = [], [], []
        step = max(1, _CHUNK // len(vi_all))
        for k in range(0, len(gidx), step):
            gs = gidx[k : k + step]
            r, p = rot[gs], pos[gs]
            rt32 = np.ascontiguousarray(r.transpose(2, 1, 0), dtype=np.float32)  # [i, j, g]
            off32 = np.einsum("gj,gji->ig", p, r).astype(np.float32)
            ok = None
            for i in range(3):
                # tool-frame coordinate i of every pair, R^T (x - p), as three outer products
                # (not @: a multithreaded BLAS product of this shape is slower on a busy
                # machine; not einsum: slower still for an inner length of 3)
                li = np.multiply.outer(xt32[0], rt32[i, 0])
                li += np.multiply.outer(xt32[1], rt32[i, 1])
                li += np.multiply.outer(xt32[2], rt32[i, 2])
                li -= off32[i]
                inside = (li >= grid_lo32[i]) & (li < grid_hi32[i])
                ok = inside if ok is None else ok & inside
            v, a = np.nonzero(ok)
            if len(v) == 0:
                continue
            lx = np.einsum("mj,mji->mi", x_all[v] - p[a], r[a])
            keep = ~np.all((lx >= region_lo) & (lx <= region_hi), axis=1)
            v, a, lx = v[keep], a[keep], lx[keep]
            cl = np.floor((lx - self.lo) / self.cell).astype(np.int64)
            np.clip(cl, 0, self.dims - 1, out=cl)
            dist = self.dist[cl[:, 0], cl[:, 1], cl[:, 2]]
            sure = dist <= hit_below
            hit[gs[a[sure]]] = True
            maybe = (dist <= clear_above) & ~sure & ~hit[gs[a]]
            pair_g.append(gs[a[maybe]])
            pair_v.append(vi_all[v[maybe]])
            pair_x.append(lx[maybe])
        if not pair_g:
            return hit
        pg, pv, px = (np.concatenate(p) for p in (pair_g, pair_v, pair_x))
        keep = ~hit[pg]
        if keep.any():
            touched = self._band_hits(
                obstacles, pg[keep], pv[keep], px[keep], placed, pos, approach, margin
            )
            hit[pg[keep][touched]] = True
        return hit

    def _band_hits(self, obstacles, pg, pv, px, placed, pos, approach, margin) -> np.ndarray:
        """Exact test of undecided (grasp, voxel) pairs: (P,) True where some sphere at some
        sample touches the voxel's cube."""
        h = obstacles.half
        reach = self.radii + margin + h * _SQRT3  # (S,)
        rho2 = (px[:, None, 0] - self.centres[None, :, 0]) ** 2 + (
            px[:, None, 1] - self.centres[None, :, 1]
        ) ** 2
        room = reach[None, :] ** 2 - rho2  # (P, S)
        pi, si = np.nonzero(room >= 0.0)
        half = np.sqrt(room[pi, si]) + 1e-9
        mid = self.centres[si, 2] - px[pi, 2]  # samples with |mid - b_t| <= half can reach
        t_lo = np.searchsorted(self.back, mid - half, side="left")
        t_hi = np.searchsorted(self.back, mid + half, side="right")
        count = t_hi - t_lo
        has = count > 0
        pi, si, t_lo, count = pi[has], si[has], t_lo[has], count[has]
        total = int(count.sum())
        out = np.zeros(len(pg), dtype=bool)
        if total == 0:
            return out
        row = np.repeat(np.arange(len(pi)), count)
        first = np.cumsum(count) - count
        t = t_lo[row] + (np.arange(total) - first[row])
        p, s = pi[row], si[row]
        g = pg[p]
        # sphere centre as collision.py places it: R c_s + (p - b_t a)
        c = placed[g, s] + (pos[g] - self.back[t][:, None] * approach[g])
        d = np.maximum(np.abs(c - obstacles.centres[pv[p]]) - h, 0.0)
        r = self.radii[s] + margin
        touch = np.einsum("mi,mi->m", d, d) <= r * r
        out[p[touch]] = True
        return out
