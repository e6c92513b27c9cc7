"""Detection pipeline runs with per-stage timings, shared by the CLI, the demo and benchmarks."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from services.common.deadline import NO_DEADLINE, Deadline
from services.detection.candidates import CandidateSet, sample_grasp_candidates
from services.detection.classifier import GraspClassifier
from services.detection.cloud import GraspRegion, ViewCloud
from services.detection.hand import HandGeometry
from services.detection.params import CandidateParams, ImageParams

STAGES = ("preprocess", "normals", "candidates", "images", "classify")


@dataclass(frozen=True)
class DetectionRun:
    candidates: CandidateSet
    images: np.ndarray
    seconds: dict[str, float | None]  # per stage and "total"; classify is None without a model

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
) -> DetectionRun:
    """Candidates, their images and, with a classifier, their scores (grasps best first).

    The images follow the classifier's representation when one is given; ``mirror_average``
    scores each as the mean over it and its three mirror images (GraspClassifier.score)."""
    if classifier is not None:
        image_params = replace(
            image_params or ImageParams(), representation=classifier.representation
        )
    t0 = time.perf_counter()
    cs = sample_grasp_candidates(cloud, hand, params, region)
    deadline.check("candidate search")
    images = cs.images(image_params)
    deadline.check("grasp images")
    if classifier is not None:
        t1 = time.perf_counter()
        scores = classifier.score(images, deadline, mirror_average=mirror_average)
        cs.timings["classify"] = time.perf_counter() - t1
        order = np.argsort(-scores, kind="stable")
        cs = replace(
            cs,
            grasps=cs.grasps.with_scores(scores)[order],
            closing=cs.closing.take(order, len(order)),
            orientation=cs.orientation[order],
        )
        images = images[order]
    total = time.perf_counter() - t0
    seconds: dict[str, float | None] = {s: cs.timings.get(s) for s in STAGES}
    seconds["total"] = total
    return DetectionRun(cs, images, seconds)
