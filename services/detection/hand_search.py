"""Hand search: Algorithm 1's Sample_Grasp_Candidates after the local frames are known.

For every sample and each of K orientations about its curvature axis, the hand starts with its
fingertips ``init_bite`` past the sample (base at b0 = init_bite - depth along the approach) at
each of F finger placements along the closing direction, and is pushed forward until a finger or
the palm touches the cloud, at most until the base reaches the sample. A placement survives if it
starts collision-free and ends with points between the fingers; of the survivors the middle one
is kept (as the reference does), then the hand is centred on the points it holds when that is
also collision-free.

All sample x orientation pairs are evaluated at once. Points within the hand's reach are reduced
to their (approach, closing) coordinates in a slab of the hand's height; a per-pair profile along
the closing direction (the nearest point ahead and any point behind, per bin) answers the F
placements with array slicing, and the chosen pose is then re-checked exactly on the points.

As in the reference, an orientation is dropped outright when a point within the hand's largest
dimension lies behind the starting base (CandidateParams.check_behind_hand).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.detection.grasps import Grasps
from services.detection.hand import HandGeometry
from services.detection.local_frames import LocalFrames
from services.detection.neighbors import NeighborIndex
from services.detection.params import CandidateParams

# Contact tolerance: a point exactly on a fingertip or on the palm face touches, it does not
# collide (float32 coordinates, so well above their rounding).
_TOUCH = 1e-6


@dataclass(frozen=True)
class ClosingRegionPoints:
    """The cloud points between the fingers of each candidate, in that candidate's hand frame."""

    candidate: np.ndarray  # (P,) index into the Grasps batch
    point: np.ndarray  # (P,) index into PreparedCloud.points
    local: np.ndarray  # (P, 3) float32 hand-frame coordinates (x in [0, depth])

    @classmethod
    def empty(cls) -> ClosingRegionPoints:
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3), np.float32))

    def subset(self, lo: int, hi: int) -> ClosingRegionPoints:
        """The points of candidates lo..hi-1, renumbered from 0."""
        m = (self.candidate >= lo) & (self.candidate < hi)
        return ClosingRegionPoints(self.candidate[m] - lo, self.point[m], self.local[m])

    def take(self, indices: np.ndarray, count: int) -> ClosingRegionPoints:
        """The points of candidates ``indices`` (out of ``count``), renumbered so that new
        candidate i is old candidate indices[i]: a subset, a permutation, or both."""
        new_id = np.full(count, -1, dtype=np.int64)
        new_id[indices] = np.arange(len(indices))
        mapped = new_id[self.candidate]
        m = mapped >= 0
        return ClosingRegionPoints(mapped[m], self.point[m], self.local[m])

    @classmethod
    def concatenate(cls, parts: list[ClosingRegionPoints], sizes: list[int]) -> ClosingRegionPoints:
        """Join the closing regions of consecutive batches holding ``sizes`` candidates each."""
        offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        return cls(
            np.concatenate([p.candidate + o for p, o in zip(parts, offsets, strict=True)]),
            np.concatenate([p.point for p in parts]),
            np.concatenate([p.local for p in parts]),
        )


@dataclass(frozen=True)
class HandSearchResult:
    grasps: Grasps
    closing: ClosingRegionPoints
    orientation: np.ndarray  # (N,) orientation index of each candidate


def orientation_angles(count: int) -> np.ndarray:
    """Evenly spaced over [-90, 90) degrees; index count // 2 is 0 (approach = -normal)."""
    return -0.5 * np.pi + np.pi * np.arange(count) / count


def reach_radius(hand: HandGeometry) -> float:
    """Radius around a sample that holds every point any hand pose of the search can touch."""
    back = hand.depth - hand.init_bite + hand.palm_thickness
    lateral = hand.outer_diameter - hand.finger_width
    return float(np.sqrt(max(back, hand.depth) ** 2 + lateral**2 + (0.5 * hand.height) ** 2))


def behind_check_radius(hand: HandGeometry) -> float:
    """The reference's neighbour radius: the largest of the hand's reach across the closing
    direction, its depth and its half height. Never above reach_radius."""
    return max(hand.outer_diameter - hand.finger_width, hand.depth, 0.5 * hand.height)


def reach_neighbours(
    index: NeighborIndex, samples: np.ndarray, hand: HandGeometry
) -> tuple[np.ndarray, np.ndarray]:
    """(indices grouped by sample, count per sample) of the points within the hand's reach."""
    return index.within_grouped(samples, reach_radius(hand))


def search_hands(
    index: NeighborIndex,
    points: np.ndarray,
    frames: LocalFrames,
    hand: HandGeometry,
    params: CandidateParams,
    frame_id: str = "",
    neighbours: tuple[np.ndarray, np.ndarray] | None = None,
) -> HandSearchResult:
    """``neighbours``: reach_neighbours of these frames' samples when the caller has them."""
    q_count = len(frames.samples)
    k_count = params.num_orientations
    if q_count == 0:
        empty = ClosingRegionPoints(
            np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3), np.float32)
        )
        return HandSearchResult(Grasps.empty(frame_id), empty, np.zeros(0, np.int64))

    fw, od, hd = hand.finger_width, hand.outer_diameter, hand.depth
    ihw = hand.inner_half_width
    b0 = hand.init_bite - hd  # base position at the start of the push
    back = b0 - hand.palm_thickness
    y_reach = od - fw

    # Points in reach, in each sample's frame: z along the curvature axis, (u, v) along the
    # normal and the binormal. Only a slab of the hand's height matters for any orientation.
    nbr, per_sample = neighbours or reach_neighbours(index, frames.samples, hand)
    # Coordinates are kept as separate float32 columns: np.take / np.repeat (neighbours come
    # grouped by sample) and elementwise arithmetic on contiguous columns are several times
    # faster than fancy indexing and einsum on (E, 3) rows, for the largest arrays of the search.
    pts = [np.ascontiguousarray(points[:, i], dtype=np.float32) for i in range(3)]
    d = [
        np.take(pts[i], nbr) - np.repeat(frames.samples[:, i].astype(np.float32), per_sample)
        for i in range(3)
    ]
    axes32 = frames.axes.astype(np.float32)
    z = d[0] * np.repeat(axes32[:, 0], per_sample)
    z += d[1] * np.repeat(axes32[:, 1], per_sample)
    z += d[2] * np.repeat(axes32[:, 2], per_sample)
    slab = np.flatnonzero(np.abs(z) <= 0.5 * hand.height)
    q_of = np.repeat(np.arange(q_count), per_sample)[slab]
    nbr, z = nbr[slab], z[slab]
    d = [np.take(c, slab) for c in d]
    normals32, binormals32 = frames.normals.astype(np.float32), frames.binormals.astype(np.float32)
    u = sum(d[i] * np.take(normals32[:, i], q_of) for i in range(3))
    v = sum(d[i] * np.take(binormals32[:, i], q_of) for i in range(3))

    angles = orientation_angles(k_count)
    cos, sin = np.cos(angles).astype(np.float32), np.sin(angles).astype(np.float32)
    # Hand frame at angle t: approach = -(cos t n + sin t b'), binormal = sin t n - cos t b'.
    x = -(u[:, None] * cos + v[:, None] * sin)  # (E, K)
    y = u[:, None] * sin - v[:, None] * cos
    seg = q_of[:, None] * k_count + np.arange(k_count)  # sample-orientation pair
    n_pairs = q_count * k_count
    behind_blocked = np.zeros(n_pairs, dtype=bool)
    if params.check_behind_hand:
        r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        near = r2 <= np.float32(behind_check_radius(hand) ** 2)
        behind_blocked[seg[near][x[near] < b0]] = True

    # Profile per pair along the closing direction: nearest x ahead of the start base (for
    # finger and palm pushes) and whether anything lies in the palm's starting slab.
    nb = int(np.ceil(2.0 * y_reach / params.bin_size))
    in_reach = (np.abs(y) < y_reach) & (x >= back) & (x <= hd)
    xs, ys, gs = x[in_reach], y[in_reach], seg[in_reach]
    bins = np.clip(((ys + y_reach) / params.bin_size).astype(np.int64), 0, nb - 1)
    key = gs * nb + bins
    ahead = xs >= b0
    nearest = np.full(q_count * k_count * nb, np.inf, dtype=np.float32)
    np.minimum.at(nearest, key[ahead], xs[ahead])
    palm_start = np.zeros(q_count * k_count * nb, dtype=bool)
    palm_start[key[~ahead]] = True
    nearest = nearest.reshape(-1, nb)
    palm_start = palm_start.reshape(-1, nb)

    placements = (
        np.linspace(-ihw, ihw, params.num_finger_placements)
        if params.num_finger_placements > 1
        else np.zeros(1)
    )
    valid = np.zeros((q_count * k_count, len(placements)), dtype=bool)
    base = np.zeros((q_count * k_count, len(placements)), dtype=np.float32)

    def bin_of(value: float) -> int:
        return int(np.clip(np.floor((value + y_reach) / params.bin_size), 0, nb - 1))

    for m, yc in enumerate(placements):  # F placements, each vectorized over all pairs
        l0, l1 = bin_of(yc - 0.5 * od), bin_of(yc - ihw)
        r0, r1 = bin_of(yc + ihw), bin_of(yc + 0.5 * od)
        finger = np.minimum(
            nearest[:, l0 : l1 + 1].min(axis=1), nearest[:, r0 : r1 + 1].min(axis=1)
        )
        inner = nearest[:, l1 + 1 : r0].min(axis=1) if r0 > l1 + 1 else np.full(len(finger), np.inf)
        start_blocked = (finger <= hand.init_bite) | palm_start[:, l0 : r1 + 1].any(axis=1)
        push = np.minimum(np.minimum(finger - hand.init_bite, inner - b0), hd - hand.init_bite)
        b = b0 + push
        valid[:, m] = ~start_blocked & (inner <= b + hd)
        base[:, m] = b

    valid &= ~behind_blocked[:, None]
    count = valid.sum(axis=1)
    pair_ok = count > 0
    rank = np.cumsum(valid, axis=1) - 1
    middle = np.argmax(valid & (rank == ((count - 1) // 2)[:, None]), axis=1)
    pairs = np.flatnonzero(pair_ok)
    yc_pair = np.full(q_count * k_count, np.nan, dtype=np.float32)
    b_pair = np.full(q_count * k_count, np.nan, dtype=np.float32)
    yc_pair[pairs] = placements[middle[pairs]]
    b_pair[pairs] = base[pairs, middle[pairs]]

    # Exact checks on the points of the surviving pairs.
    keep = pair_ok[seg]
    ex, ey, eg = x[keep], y[keep], seg[keep]
    ez = np.broadcast_to(z[:, None], x.shape)[keep]
    ep = np.broadcast_to(nbr[:, None], x.shape)[keep]

    def members(yc: np.ndarray) -> np.ndarray:
        dy = ey - yc[eg]
        b = b_pair[eg]
        return (np.abs(dy) < ihw) & (ex >= b) & (ex <= b + hd)

    def collides(yc: np.ndarray) -> np.ndarray:
        ady = np.abs(ey - yc[eg])
        b = b_pair[eg]
        in_finger = (ady >= ihw) & (ady <= 0.5 * od) & (ex >= back) & (ex < b + hd - _TOUCH)
        in_palm_path = (ady < ihw) & (ex >= back) & (ex < b - _TOUCH)
        hit = (in_finger | in_palm_path).astype(np.float64)
        return np.bincount(eg, weights=hit, minlength=n_pairs) > 0

    inside = members(yc_pair)
    lo = np.full(n_pairs, np.inf, dtype=np.float32)
    hi = np.full(n_pairs, -np.inf, dtype=np.float32)
    np.minimum.at(lo, eg[inside], ey[inside])
    np.maximum.at(hi, eg[inside], ey[inside])
    centred = np.full(n_pairs, np.nan, dtype=np.float32)
    centred[pairs] = 0.5 * (lo[pairs] + hi[pairs])
    use_centred = pair_ok & ~collides(centred)
    final_yc = np.where(use_centred, centred, yc_pair)
    final_ok = pair_ok & ~collides(final_yc)

    inside = members(final_yc) & final_ok[eg]
    held = np.bincount(eg[inside], minlength=n_pairs)
    final_ok &= held > 0
    lo[:] = np.inf
    hi[:] = -np.inf
    np.minimum.at(lo, eg[inside], ey[inside])
    np.maximum.at(hi, eg[inside], ey[inside])

    chosen = np.flatnonzero(final_ok)
    q_sel, k_sel = chosen // k_count, chosen % k_count
    n = frames.normals[q_sel]
    bprime = frames.binormals[q_sel]
    c, s = np.cos(angles[k_sel])[:, None], np.sin(angles[k_sel])[:, None]
    approach = -(c * n + s * bprime)
    binormal = s * n - c * bprime
    rotations = np.stack([approach, binormal, frames.axes[q_sel]], axis=2)
    b_sel = b_pair[chosen].astype(np.float64)[:, None]
    y_sel = final_yc[chosen].astype(np.float64)[:, None]
    positions = frames.samples[q_sel] + b_sel * approach + y_sel * binormal
    widths = (hi[chosen] - lo[chosen]).astype(np.float64)
    grasps = Grasps(
        positions, rotations, widths, sample_points=frames.samples[q_sel].copy(), frame_id=frame_id
    )

    candidate_of_pair = np.full(n_pairs, -1, dtype=np.int64)
    candidate_of_pair[chosen] = np.arange(len(chosen))
    g_in = eg[inside]
    local = np.stack(
        [ex[inside] - b_pair[g_in], ey[inside] - final_yc[g_in], ez[inside]], axis=1
    ).astype(np.float32)
    closing = ClosingRegionPoints(candidate_of_pair[g_in], ep[inside].astype(np.int64), local)
    return HandSearchResult(grasps, closing, k_sel.astype(np.int64))
