"""Detection pipeline runs with per-stage timings, shared by the CLI, the demo and benchmarks."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from services.common.deadline import NO_DEADLINE, Deadline
from services.detection.budget import DetectionBudget
from services.detection.candidates import (
    CandidateChunk,
    CandidateSet,
    candidate_chunks,
    search_inputs,
)
from services.detection.classifier import GraspClassifier
from services.detection.cloud import GraspRegion, ViewCloud
from services.detection.grasps import Grasps
from services.detection.hand import HandGeometry
from services.detection.hand_search import ClosingRegionPoints
from services.detection.images import num_channels
from services.detection.params import CandidateParams, ImageParams
from services.detection.tabletop import TabletopScene

STAGES = ("preprocess", "normals", "candidates", "images", "classify")


@dataclass(frozen=True)
class DetectionRun:
    candidates: CandidateSet
    images: np.ndarray | None  # None when run with a budget (only the grasps are kept)
    seconds: dict[str, float | None]  # per stage and "total"; classify is None without a model
    region_points: int = 0  # the pool the samples were drawn from (candidates.region_pool)
    scene: TabletopScene | None = None  # with tabletop or sample_above_plane

    @property
    def points_held(self) -> np.ndarray:
        """Cloud points between the fingers of each candidate."""
        return np.bincount(self.candidates.closing.candidate, minlength=len(self.candidates.grasps))


def run_detection(
    cloud: ViewCloud,
    params: CandidateParams | None = None,
    image_params: ImageParams | None = None,
    hand: HandGeometry | None = None,
    region: GraspRegion | None = None,
    classifier: GraspClassifier | None = None,
    deadline: Deadline = NO_DEADLINE,
    mirror_average: bool = False,
    budget: DetectionBudget | None = None,
) -> DetectionRun:
    """Candidates, their images and, with a classifier, their scores (grasps best first).

    The images follow the classifier's representation when one is given; ``mirror_average``
    scores each as the mean over it and its three mirror images (GraspClassifier.score).

    With a ``budget`` the samples are searched, imaged and scored in chunks that fit it
    (budget.py) and only the grasps are kept: the run's images are then None and its closing
    regions empty. Its grasps and scores equal those of a run without a budget: each sample is
    searched on its own and the network sees the same batches (images wait across chunks
    until a whole batch of the classifier's size is there)."""
    if classifier is not None:
        image_params = replace(
            image_params or ImageParams(), representation=classifier.representation
        )
    image_params = image_params or ImageParams()
    hand = hand or HandGeometry()
    params = params or CandidateParams()
    t0 = time.perf_counter()
    image_bytes = num_channels(image_params.representation) * image_params.size**2
    if budget is not None:  # refused before any work when even the fixed part cannot fit
        budget.for_chunks(len(cloud.points), params.num_samples, params.num_orientations)
    inputs = search_inputs(cloud, params, region)
    timings = inputs.timings
    timings.setdefault("images", 0.0)
    keep_all = budget is None
    grasps, closings, orientations, images, scores = [], [], [], [], []
    pending: list[np.ndarray] = []  # images waiting for a whole classifier batch

    def classify(final: bool) -> None:
        """Score the pending images in whole classifier batches (and, ``final``, the rest),
        copying at most one batch: the chunks' images are never joined into one array."""
        batch = classifier.batch_size
        total = sum(len(a) for a in pending)
        while total >= batch or (final and total > 0):
            take, parts = min(batch, total), []
            need = take
            while need:
                head = pending[0]
                parts.append(head[:need])
                if len(head) <= need:
                    pending.pop(0)
                else:
                    pending[0] = head[need:]
                need -= len(parts[-1])
            x = parts[0] if len(parts) == 1 else np.concatenate(parts)
            t = time.perf_counter()
            scores.append(classifier.score(x, deadline, mirror_average=mirror_average))
            timings["classify"] = timings.get("classify", 0.0) + time.perf_counter() - t
            total -= take

    t_search = time.perf_counter()
    search_s = 0.0
    for chunk in candidate_chunks(
        inputs, hand, params, cloud.frame_id, budget, image_bytes, deadline
    ):
        search_s += time.perf_counter() - t_search
        deadline.check("candidate search")
        cs = inputs.candidate_set(chunk, hand, params.workers)
        chunk_images = cs.images(image_params)
        timings["images"] += cs.timings["images"]
        deadline.check("grasp images")
        grasps.append(chunk.grasps)
        orientations.append(chunk.orientation)
        if keep_all:
            closings.append(chunk.closing)
            images.append(chunk_images)
        if classifier is not None:
            pending.append(chunk_images)
            classify(final=False)
        t_search = time.perf_counter()
    timings["candidates"] += search_s
    if classifier is not None and pending:
        classify(final=True)
    if not grasps:  # a budgeted run with no samples (without one there is always a chunk)
        grasps, orientations = [Grasps.empty(cloud.frame_id)], [np.zeros(0, np.int64)]
    all_grasps = Grasps.concatenate(grasps)
    orientation = np.concatenate(orientations)
    sizes = [len(g) for g in grasps]
    closing = (
        ClosingRegionPoints.concatenate(closings, sizes)
        if keep_all
        else ClosingRegionPoints.empty()
    )
    all_images = np.concatenate(images) if keep_all else None
    if classifier is not None:
        all_scores = np.concatenate(scores) if scores else np.zeros(0)
        order = np.argsort(-all_scores, kind="stable")
        all_grasps = all_grasps.with_scores(all_scores)[order]
        orientation = orientation[order]
        if keep_all:
            closing = closing.take(order, len(order))
            all_images = all_images[order]
    cs = inputs.candidate_set(
        CandidateChunk(all_grasps, closing, orientation), hand, params.workers, timings
    )
    seconds: dict[str, float | None] = {s: timings.get(s) for s in STAGES}
    seconds["total"] = time.perf_counter() - t0
    return DetectionRun(cs, all_images, seconds, inputs.region_points, inputs.scene)
