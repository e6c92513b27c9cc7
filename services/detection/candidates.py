"""Step 1 of Algorithm 1, end to end: CV, C_G and theta in; a batch of grasp candidates out."""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from graspd.schema.errors import InvalidArgumentError, ResourceExhaustedError
from services.common.deadline import NO_DEADLINE, Deadline
from services.detection.budget import DetectionBudget, MiB, split_by_cost
from services.detection.cloud import GraspRegion, ViewCloud
from services.detection.grasps import Grasps
from services.detection.hand import HandGeometry
from services.detection.hand_search import (
    ClosingRegionPoints,
    HandSearchResult,
    reach_neighbours,
    search_hands,
)
from services.detection.images import grasp_images, num_channels
from services.detection.local_frames import LocalFrames, estimate_frames
from services.detection.neighbors import NeighborIndex
from services.detection.parallel import map_chunks
from services.detection.params import CandidateParams, ImageParams
from services.detection.preprocess import PreparedCloud, prepare_cloud
from services.detection.support_plane import fit_support_plane
from services.detection.tabletop import TabletopScene, find_tabletop


@dataclass(frozen=True)
class CandidateSet:
    grasps: Grasps
    closing: ClosingRegionPoints
    prepared: PreparedCloud
    hand: HandGeometry
    num_samples: int  # samples drawn from C_G (before frames without neighbours are dropped)
    orientation: np.ndarray  # (N,) index into hand_search.orientation_angles of each candidate
    timings: dict[str, float] = field(default_factory=dict)

    workers: int = 0

    def images(self, params: ImageParams | None = None, dtype: type = np.uint8) -> np.ndarray:
        """Grasp images of every candidate (see images.py for the channel layout)."""
        params = params or ImageParams()
        t0 = time.perf_counter()
        n = len(self.grasps)
        out = np.zeros((n, num_channels(params.representation), params.size, params.size), dtype)

        def chunk(lo: int, hi: int) -> None:
            grasp_images(
                self.grasps[lo:hi],
                self.closing.subset(lo, hi),
                self.prepared.normals,
                self.prepared.visibility,
                self.hand,
                params,
                dtype,
                out[lo:hi],
            )

        map_chunks(chunk, n, self.workers)
        self.timings["images"] = time.perf_counter() - t0
        return out


@dataclass(frozen=True)
class RegionPool:
    """Where the samples were drawn from: the pool's positions, and the tabletop scene (or
    the plane alone, with sample_above_plane) that narrowed it."""

    points: np.ndarray
    scene: TabletopScene | None = None


def region_pool(
    prepared: PreparedCloud,
    region: GraspRegion | None,
    seed: int,
    above_plane: float | None = None,
    tabletop: bool = False,
) -> RegionPool:
    """The positions samples are drawn from: C_G's preprocessed points (or its given sample
    points), above the support plane with ``above_plane``, on the clusters standing on it
    with ``tabletop`` (tabletop.py; the height cut is ``above_plane`` when given)."""
    if region is not None and region.sample_points is not None:
        return RegionPool(region.sample_points)
    if region is None:
        candidates = np.arange(len(prepared.points))
    elif region.indices is not None:
        n_in = len(prepared.voxel_of_input)
        bad = (region.indices < 0) | (region.indices >= n_in)
        if bad.any():
            raise InvalidArgumentError(
                region.field,
                f"index {int(region.indices[bad][0])} is out of range for {n_in} points",
            )
        voxels = prepared.voxel_of_input[region.indices]
        candidates = np.unique(voxels[voxels >= 0])
        if len(candidates) == 0:
            raise InvalidArgumentError(
                region.field,
                "none of these points survives preprocessing "
                "(all are non-finite or outside the workspace)",
            )
    else:
        assert region.box is not None
        candidates = np.flatnonzero(region.box.contains(prepared.points))
        if len(candidates) == 0:
            raise InvalidArgumentError(region.field, "holds no point of the cloud")
    scene = None
    if tabletop:
        scene = find_tabletop(
            prepared.points, prepared.viewpoints, seed, above_plane, prepared.normals
        )
        candidates = candidates[scene.mask(len(prepared.points))[candidates]]
    elif above_plane is not None:
        plane = fit_support_plane(prepared.points, prepared.viewpoints, seed)
        if plane is not None:
            scene = TabletopScene(plane)
            candidates = candidates[plane.height(prepared.points[candidates]) > above_plane]
    return RegionPool(prepared.points[candidates], scene)


def draw_samples(pool: np.ndarray, num_samples: int, seed: int) -> np.ndarray:
    """Up to ``num_samples`` of the pool's positions, uniformly at random without replacement."""
    rng = np.random.default_rng(seed)
    if len(pool) > num_samples:
        pool = pool[np.sort(rng.choice(len(pool), size=num_samples, replace=False))]
    return pool


@dataclass(frozen=True)
class SearchInputs:
    """What the hand search runs on: the prepared cloud, its neighbour index and the samples'
    local frames."""

    prepared: PreparedCloud
    index: NeighborIndex
    frames: LocalFrames
    num_samples: int
    timings: dict[str, float]
    region_points: int = 0  # the pool the samples were drawn from
    scene: TabletopScene | None = None

    def candidate_set(
        self, chunk: CandidateChunk, hand: HandGeometry, workers: int, timings: dict | None = None
    ) -> CandidateSet:
        """A chunk's candidates on this cloud, as a CandidateSet (for their images)."""
        return CandidateSet(
            chunk.grasps,
            chunk.closing,
            self.prepared,
            hand,
            self.num_samples,
            chunk.orientation,
            {} if timings is None else timings,
            workers,
        )


@dataclass(frozen=True)
class CandidateChunk:
    """The candidates of a contiguous run of samples, after the aperture filter."""

    grasps: Grasps
    closing: ClosingRegionPoints
    orientation: np.ndarray


def search_inputs(
    cloud: ViewCloud, params: CandidateParams, region: GraspRegion | None = None
) -> SearchInputs:
    timings: dict[str, float] = {}
    prepared = prepare_cloud(cloud, params, timings)
    t0 = time.perf_counter()
    pool = region_pool(prepared, region, params.seed, params.sample_above_plane, params.tabletop)
    samples = draw_samples(pool.points, params.num_samples, params.seed)
    index = NeighborIndex(prepared.points)
    frames = estimate_frames(
        index, prepared.normals, samples, params.frame_radius, params.frame_max_nn
    )
    # "candidates" starts with the sampling and the frames; the search adds its own time.
    timings["candidates"] = time.perf_counter() - t0
    return SearchInputs(
        prepared, index, frames, len(samples), timings, len(pool.points), pool.scene
    )


def candidate_chunks(
    inputs: SearchInputs,
    hand: HandGeometry,
    params: CandidateParams,
    frame_id: str = "",
    budget: DetectionBudget | None = None,
    image_bytes: int = 0,
    deadline: Deadline = NO_DEADLINE,
) -> Iterator[CandidateChunk]:
    """The hand search over all samples, in contiguous chunks that each fit ``budget`` (its
    estimate covers the search and ``image_bytes`` per candidate); one chunk without a budget.
    The candidates are the same whatever the chunks: each sample is searched on its own."""
    frames, points = inputs.frames, inputs.prepared.points
    n = len(frames.samples)
    if budget is None:
        yield _search_run(inputs, 0, n, None, hand, params, frame_id)
        return
    k = params.num_orientations
    left = budget.for_chunks(len(inputs.prepared.points), n, k)
    block = budget.first_block(len(points), k, image_bytes, left)
    lo = 0
    while lo < n:
        hi = min(n, lo + block)
        deadline.check("candidate search")
        nbr, per = reach_neighbours(inputs.index, frames.samples[lo:hi], hand)
        costs = budget.per_sample(per, k, image_bytes)
        worst = int(np.argmax(costs))
        if costs[worst] > left:
            raise ResourceExhaustedError(
                "cloud",
                f"{int(per[worst])} points lie within the hand's reach of one sample: searching "
                f"it would take about {costs[worst] / MiB:.0f} MiB, more than the "
                f"{left / MiB:.0f} MiB this request has left (--max-request-memory-mb); "
                "use a coarser voxel_size_m or fewer points",
            )
        starts = np.concatenate([[0], np.cumsum(per)])
        for a, b in split_by_cost(costs, left):
            deadline.check("candidate search")
            neighbours = (nbr[starts[a] : starts[b]], per[a:b])
            yield _search_run(inputs, lo + a, lo + b, neighbours, hand, params, frame_id)
        block = int(np.clip(left // max(int(costs.mean()), 1), 1, 4096))
        lo = hi


def _search_run(
    inputs: SearchInputs,
    lo: int,
    hi: int,
    neighbours: tuple[np.ndarray, np.ndarray] | None,
    hand: HandGeometry,
    params: CandidateParams,
    frame_id: str,
) -> CandidateChunk:
    """Samples lo..hi-1 searched on the worker threads (neighbours: theirs, if known)."""
    frames, points = inputs.frames[lo:hi], inputs.prepared.points
    starts = None if neighbours is None else np.concatenate([[0], np.cumsum(neighbours[1])])

    def part(a: int, b: int) -> HandSearchResult:
        nb = None
        if neighbours is not None:
            nb = (neighbours[0][starts[a] : starts[b]], neighbours[1][a:b])
        return search_hands(inputs.index, points, frames[a:b], hand, params, frame_id, nb)

    parts = map_chunks(part, hi - lo, params.workers, min_chunk=32)
    grasps = Grasps.concatenate([p.grasps for p in parts])
    closing = ClosingRegionPoints.concatenate(
        [p.closing for p in parts], [len(p.grasps) for p in parts]
    )
    orientation = np.concatenate([p.orientation for p in parts])
    keep = aperture_ok(grasps.widths, params)
    if not keep.all():
        kept = np.flatnonzero(keep)
        grasps, orientation = grasps[kept], orientation[kept]
        closing = closing.take(kept, len(keep))
    return CandidateChunk(grasps, closing, orientation)


def sample_grasp_candidates(
    cloud: ViewCloud,
    hand: HandGeometry | None = None,
    params: CandidateParams | None = None,
    region: GraspRegion | None = None,
) -> CandidateSet:
    """Every candidate at once, with its closing region (datasets, tests, the CLI); the
    detector runs the same search in chunks (pipeline.run_detection)."""
    hand = hand or HandGeometry()
    params = params or CandidateParams()
    inputs = search_inputs(cloud, params, region)
    t0 = time.perf_counter()
    (chunk,) = candidate_chunks(inputs, hand, params, cloud.frame_id)
    inputs.timings["candidates"] += time.perf_counter() - t0
    return inputs.candidate_set(chunk, hand, params.workers, inputs.timings)


def aperture_ok(widths: np.ndarray, params: CandidateParams) -> np.ndarray:
    """Which grasp widths lie within [min_aperture, max_aperture] (the reference's filter)."""
    ok = np.ones(len(widths), dtype=bool)
    if params.min_aperture is not None:
        ok &= widths >= params.min_aperture
    if params.max_aperture is not None:
        ok &= widths <= params.max_aperture
    return ok
