"""Grasp images (section III-C): the closing region voxelized at 60^3 and projected.

The closing region of a candidate is the cuboid between the fingers: x (approach) in
[0, depth], y (binormal) in [-w, w] with w = outer_diameter / 2 - finger_width, z (hand axis) in
[-height / 2, height / 2], scaled to the unit cube and cut into ``size``^3 voxels. Per voxel:
occupancy V (a cloud point falls in it), unobserved U (visibility.py) and the averaged outward
normal, expressed in the hand frame. The paper's voxel axes map to the hand frame as
x -> approach, y -> hand (curvature) axis, z -> binormal.

Projection p is taken along hand axis p (0 approach, 1 binormal, 2 hand axis); its image rows
and columns are the two remaining hand axes in increasing order (along approach: rows binormal,
cols hand axis; along binormal: rows approach, cols hand axis; along hand axis: rows approach,
cols binormal). With h in 1..size the voxel index along the projection axis:

    I_o = sum(h V) / sum(V) / size          averaged height of occupied voxels, in (0, 1]
    I_u = sum(h U) / sum(U) / size          averaged height of unobserved voxels, in (0, 1]
    I_n = |sum(n V)| / sum(V)               per component (approach, binormal, axis), in [0, 1]
    I_f = sum(h F) / sum(F) / size          F = not (V or U): observed free voxels (Kappler)

and 0 where the denominator is 0. Channel order (``channel_names`` gives the same):

    "15":      for p in (approach, binormal, axis): I_o, I_u, I_n.a, I_n.b, I_n.c
    "12":      for p in (approach, binormal, axis): I_o, I_n.a, I_n.b, I_n.c
    "3":       along the hand (curvature) axis: I_n.a, I_n.b, I_n.c (ten Pas and Platt 2015)
    "kappler": along the approach: I_o, I_u, I_f (Kappler et al. 2015, Herzog et al. 2012)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.detection.grasps import Grasps
from services.detection.hand import HandGeometry
from services.detection.hand_search import ClosingRegionPoints
from services.detection.neighbors import NeighborIndex
from services.detection.params import ImageParams
from services.detection.visibility import VisibilityModel

_AXES = ("approach", "binormal", "axis")


def channel_names(representation: str) -> list[str]:
    normals = ["n_approach", "n_binormal", "n_axis"]
    if representation == "15":
        return [f"{p}:{c}" for p in _AXES for c in ["I_o", "I_u", *normals]]
    if representation == "12":
        return [f"{p}:{c}" for p in _AXES for c in ["I_o", *normals]]
    if representation == "3":
        return [f"axis:{c}" for c in normals]
    if representation == "kappler":
        return ["approach:I_o", "approach:I_u", "approach:I_f"]
    raise ValueError(f"unknown representation {representation!r}")


def num_channels(representation: str) -> int:
    return len(channel_names(representation))


def points_in_closing_regions(
    grasps: Grasps, points: np.ndarray, index: NeighborIndex, hand: HandGeometry
) -> ClosingRegionPoints:
    """The closing-region points of arbitrary grasps (the hand search returns them directly)."""
    ihw = hand.inner_half_width
    centre_local = np.array([0.5 * hand.depth, 0.0, 0.0])
    centres = grasps.positions + grasps.rotations @ centre_local
    radius = float(np.linalg.norm([0.5 * hand.depth, ihw, 0.5 * hand.height]))
    nbr, per_grasp = index.within_grouped(centres, radius)
    # Column-wise (SoA) with np.take / np.repeat: the pairs number millions on dense meshes.
    d = [
        np.take(np.ascontiguousarray(points[:, i]), nbr)
        - np.repeat(grasps.positions[:, i], per_grasp)
        for i in range(3)
    ]
    rot = grasps.rotations

    def coord(axis: int, rows: np.ndarray | None = None) -> np.ndarray:
        cols = [rot[:, j, axis] for j in range(3)]
        if rows is None:
            return sum(d[j] * np.repeat(cols[j], per_grasp) for j in range(3))
        return sum(d[j][rows] * np.take(cols[j], g[rows]) for j in range(3))

    g = np.repeat(np.arange(len(grasps)), per_grasp)
    z = coord(2)
    keep = np.flatnonzero(np.abs(z) <= 0.5 * hand.height)
    x = coord(0, keep)
    y = coord(1, keep)
    inside = (x >= 0) & (x <= hand.depth) & (np.abs(y) < ihw)
    rows = keep[inside]
    local = np.stack([x[inside], y[inside], z[rows]], axis=1).astype(np.float32)
    return ClosingRegionPoints(g[rows], nbr[rows], local)


def _voxel_indices(local: np.ndarray, hand: HandGeometry, size: int) -> np.ndarray:
    ihw = hand.inner_half_width
    unit = np.stack(
        [
            local[:, 0] / hand.depth,
            (local[:, 1] + ihw) / (2.0 * ihw),
            local[:, 2] / hand.height + 0.5,
        ],
        axis=1,
    )
    return np.clip((unit * size).astype(np.int64), 0, size - 1)


@dataclass(frozen=True)
class _OccupiedVoxels:
    candidate: np.ndarray  # (V,)
    index: np.ndarray  # (3, V) voxel index along approach, binormal, hand axis
    normal: np.ndarray  # (3, V) unit averaged normal, hand-frame components


def _occupied_voxels(
    grasps: Grasps,
    closing: ClosingRegionPoints,
    normals: np.ndarray,
    hand: HandGeometry,
    size: int,
) -> _OccupiedVoxels:
    vox = _voxel_indices(closing.local, hand, size)
    key = ((closing.candidate * size + vox[:, 0]) * size + vox[:, 1]) * size + vox[:, 2]
    uniq, inverse = np.unique(key, return_inverse=True)
    # Sum the world-frame normals per voxel first, then rotate once per voxel: fewer voxels
    # than points, and the sum commutes with the rotation.
    nw = np.take(normals, closing.point, axis=0)
    summed = np.stack([np.bincount(inverse, weights=nw[:, j]) for j in range(3)])
    cand = uniq // size**3
    rot = np.take(grasps.rotations.reshape(-1, 9), cand, axis=0)  # row-major R[j, i] at 3j+i
    local = np.stack([sum(rot[:, 3 * j + i] * summed[j] for j in range(3)) for i in range(3)])
    local /= np.maximum(np.sqrt((local**2).sum(axis=0)), 1e-12)
    index = np.stack([(uniq // size**2) % size, (uniq // size) % size, uniq % size])
    return _OccupiedVoxels(cand, index, local)


def _unobserved_cells(
    grasps: Grasps, visibility: VisibilityModel, hand: HandGeometry, grid: int
) -> np.ndarray:
    """(N, G, G, G) bool: U on the coarse grid, cell centres tested against every camera."""
    ihw = hand.inner_half_width
    c = (np.arange(grid) + 0.5) / grid
    steps = (c * hand.depth, (2.0 * c - 1.0) * ihw, (c - 0.5) * hand.height)
    return visibility.unobserved_grid(grasps.positions, grasps.rotations, steps)


def grasp_images(
    grasps: Grasps,
    closing: ClosingRegionPoints,
    normals: np.ndarray,
    visibility: VisibilityModel | None,
    hand: HandGeometry,
    params: ImageParams | None = None,
    dtype: type = np.uint8,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """(N, C, size, size) images of every grasp, channels as in the module notes.

    uint8 (the default) holds round(255 * value): what the dataset stores and the classifier
    reads, at a quarter of float32's memory traffic. float32 gives the values themselves.
    """
    params = params or ImageParams()
    rep, size = str(params.representation), params.size
    n = len(grasps)
    shape = (n, num_channels(rep), size, size)
    if out is None:
        out = np.zeros(shape, dtype=dtype)
    elif out.shape != shape or out.dtype != np.dtype(dtype):
        raise ValueError(f"out must be a zeroed {np.dtype(dtype).name} array of shape {shape}")
    if n == 0:
        return out
    scale = 255.0 if np.dtype(dtype) == np.uint8 else 1.0

    def store(channel: int, flat_pixels: np.ndarray, values: np.ndarray) -> None:
        # Index by (candidate, row, col): out[:, channel] is not contiguous, so a reshape of it
        # would be a copy and the writes would be lost.
        cand, rem = np.divmod(flat_pixels, size * size)
        row, col = np.divmod(rem, size)
        out[cand, channel, row, col] = np.rint(values * 255.0) if scale == 255.0 else values

    # Occupied voxels and their averaged normals in the hand frame; everything below works on
    # these (sparse) voxels and the pixels they project to, not on dense 60^3 grids.
    occ = _occupied_voxels(grasps, closing, normals, hand, size)
    grid = params.occlusion_grid
    factor = size // grid
    u_cols: list[tuple[np.ndarray, np.ndarray]] = []
    if rep in ("15", "kappler"):
        if visibility is None:
            raise ValueError("representation needs the unobserved volume: pass a visibility model")
        u_cells = _unobserved_cells(grasps, visibility, hand, grid).astype(np.float32)
        cell_h = (np.arange(grid) * factor + 0.5 * (factor + 1)).astype(np.float32)
        # Column count and height sum of U along each projection axis, on the coarse grid.
        u_cols = [
            (u_cells.sum(axis=p + 1), np.tensordot(u_cells, cell_h, axes=([p + 1], [0])))
            for p in range(3)
        ]

    def upsample_into(channel: int, coarse: np.ndarray) -> None:
        """Write an (N, G, G) image as nearest-upsampled (N, size, size)."""
        view = out[:, channel].reshape(n, grid, factor, grid, factor)
        view[...] = (np.rint(coarse * 255.0).astype(np.uint8) if scale == 255.0 else coarse)[
            :, :, None, :, None
        ]

    channel = 0

    def projection(p: int, names: tuple[str, ...]) -> None:
        nonlocal channel
        rows, cols = [a for a in range(3) if a != p]
        pix = (occ.candidate * size + occ.index[rows]) * size + occ.index[cols]
        h = occ.index[p] + 1.0
        upix, pinv, count = np.unique(pix, return_inverse=True, return_counts=True)
        sum_h = np.bincount(pinv, weights=h)
        for name in names:
            if name == "I_o":
                store(channel, upix, sum_h / count / size)
            elif name.startswith("n_"):
                i = ("n_approach", "n_binormal", "n_axis").index(name)
                store(channel, upix, np.abs(np.bincount(pinv, weights=occ.normal[i])) / count)
            elif name == "I_u":
                cu, su = u_cols[p]
                upsample_into(channel, np.where(cu > 0, su / np.maximum(cu, 1) / size, 0.0))
            else:
                # I_f: observed free voxels F = not (V or U). Start from the free voxels of
                # the U grid alone, then correct the pixels that hold occupied voxels.
                cu, su = u_cols[p]
                free_n = size - factor * cu
                free_s = size * (size + 1) / 2.0 - factor * su
                upsample_into(
                    channel, np.where(free_n > 0, free_s / np.maximum(free_n, 1), 0.0) / size
                )
                vc = occ.index // factor
                both = u_cells[occ.candidate, vc[0], vc[1], vc[2]].astype(np.float64)
                c_vu = np.bincount(pinv, weights=both)
                s_vu = np.bincount(pinv, weights=h * both)
                pc, pr, pcol = upix // size**2, (upix // size) % size, upix % size
                f_n = free_n[pc, pr // factor, pcol // factor] - count + c_vu
                f_s = free_s[pc, pr // factor, pcol // factor] - sum_h + s_vu
                store(channel, upix, np.where(f_n > 0, f_s / np.maximum(f_n, 1), 0.0) / size)
            channel += 1

    normals3 = ("n_approach", "n_binormal", "n_axis")
    if rep == "15":
        for p in range(3):
            projection(p, ("I_o", "I_u", *normals3))
    elif rep == "12":
        for p in range(3):
            projection(p, ("I_o", *normals3))
    elif rep == "3":
        projection(2, normals3)
    else:
        projection(0, ("I_o", "I_u", "I_f"))
    return out
