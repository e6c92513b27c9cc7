"""The detection service's core: models loaded once, requests run under a concurrency limit.

Transport-free (no grpc, fastapi or protobuf here): api.py (both transports) decodes its
messages with wire.py into a DetectRequest and call Detector.detect.

Concurrency model: any number of callers may call detect() at once from the transports'
thread pools; at most ``max_concurrent`` detections run at a time (default 1) and the others
wait for a slot, each until its own deadline. ``light_slots`` more (default 1) serve only small
requests (a few samples on a small cloud) while the regular slots are busy, so that a heavy
request, which may run until the service's maximum call time, cannot keep a light one waiting
(docs/reliability.md). Each detection stays under its memory budget (budget.py), so the
process needs at most (max_concurrent + light_slots) budgets above its idle size. One detection
already uses every core (candidate search and images split across ``threads`` threads, the CNN
across its backend's threads), so running more at once on a small machine only makes each
slower. The classifiers are read-only after load() and safe to share; results do not depend on
how many requests run together (tests/test_detection_service.py checks 8 parallel against 8 serial).
"""

from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass, field, replace

import torch

from graspd.schema.errors import (
    DeadlineExceededError,
    InvalidArgumentError,
    ResourceExhaustedError,
)
from services.common.deadline import NO_DEADLINE, Deadline
from services.detection.budget import DetectionBudget
from services.detection.classifier import DEFAULT_WEIGHTS, GraspClassifier
from services.detection.cloud import GraspRegion, ViewCloud
from services.detection.clustering import cluster_grasps
from services.detection.grasps import Grasps
from services.detection.hand import HandGeometry
from services.detection.params import CandidateParams, ImageParams
from services.detection.pipeline import run_detection
from services.detection.tabletop import TabletopScene


@dataclass(frozen=True)
class DetectRequest:
    cloud: ViewCloud
    region: GraspRegion | None = None
    hand: HandGeometry = field(default_factory=HandGeometry)
    params: CandidateParams = field(default_factory=CandidateParams)
    representation: str = "15"
    min_score: float = 0.0
    max_grasps: int = 0  # 0: all
    cluster: bool = False
    cluster_min_inliers: int = 1
    mirror_average: bool = False  # score as the mean over the image and its 3 mirror images


@dataclass(frozen=True)
class DetectResult:
    grasps: Grasps  # best first
    points_used: int
    candidate_count: int
    seconds: dict[str, float]
    model: str
    region_points: int = 0
    scene: TabletopScene | None = None


@dataclass(frozen=True)
class DetectorConfig:
    threads: int = 0  # 0: every available CPU
    max_concurrent: int = 1
    representations: tuple[str, ...] = ("15", "3")
    weights: dict[str, str] = field(
        default_factory=dict
    )  # representation -> file (default: shipped)
    precision: str = "auto"
    backend: str = "auto"  # auto | torch | openvino (backends.resolve_backend)
    device: str = "auto"  # auto | cpu | cuda (auto: cuda where torch sees a GPU)
    # representation -> expected sha256 of a custom weights file (shipped ones: the model card)
    weights_sha256: dict[str, str] = field(default_factory=dict)
    # Working memory one detection may use (budget.py); None: no bound (in-process tools).
    max_request_memory_mb: float | None = None
    # The largest response a transport accepts: a result that would not fit is refused.
    max_response_bytes: int | None = None
    # Slots only small requests may take, so that one still gets an answer in seconds while
    # heavy ones hold every regular slot (docs/reliability.md).
    light_slots: int = 1
    light_max_samples: int = 100
    light_max_points: int = 50_000


# Encoded size of one grasp in a response (pose, axes, width, score, sample point), with room.
RESPONSE_BYTES_PER_GRASP = 200


class DetectionSlots:
    """``regular`` slots any detection may take and ``light`` slots only small ones may take
    when no regular one is free. Waiting ends at the caller's deadline."""

    def __init__(self, regular: int, light: int) -> None:
        self.free = {"regular": regular, "light": light}
        self._cond = threading.Condition()

    def acquire(self, light: bool, deadline: Deadline) -> str:
        kinds = ("regular", "light") if light else ("regular",)
        with self._cond:
            while True:
                for kind in kinds:
                    if self.free[kind] > 0:
                        self.free[kind] -= 1
                        return kind
                left = deadline.remaining()
                if left is not None and left <= 0:
                    raise DeadlineExceededError(
                        "deadline exceeded waiting for a free detection slot"
                    )
                self._cond.wait(timeout=left)

    def release(self, kind: str) -> None:
        with self._cond:
            self.free[kind] += 1
            self._cond.notify_all()


class Detector:
    def __init__(self, config: DetectorConfig | None = None) -> None:
        self.config = config or DetectorConfig()
        self.classifiers: dict[str, GraspClassifier] = {}
        self.model_ids: dict[str, str] = {}
        c = self.config
        self._slots = DetectionSlots(max(1, c.max_concurrent), max(0, c.light_slots))
        self.threads = self.config.threads or len(os.sched_getaffinity(0))

    def load(self) -> None:
        """Load every configured model (the service is ready after this)."""
        torch.set_num_threads(self.threads)
        for rep in self.config.representations:
            path = self.config.weights.get(rep) or DEFAULT_WEIGHTS.get(rep)
            expected = self.config.weights_sha256.get(rep)
            c = self.config
            clf = GraspClassifier.load(
                path,
                rep,
                c.precision,
                expected,
                c.backend,
                c.device,
                self.threads,
                concurrency=max(1, c.max_concurrent) + max(0, c.light_slots),
            )
            # Full batches through the network now: the first request does not pay for the
            # kernels' set-up, and the buffers count in the idle process, not in a request.
            clf.runner.warm_up()
            self.classifiers[rep] = clf
            self.model_ids[rep] = (
                f"{rep}-channel LeNet {clf.description} sha256:{clf.meta['sha256'][:16]}"
            )

    def is_light(self, req: DetectRequest) -> bool:
        """A small request (one object's scan, a few samples) that may use the light slots."""
        c = self.config
        return (
            req.params.num_samples <= c.light_max_samples
            and len(req.cloud.points) <= c.light_max_points
        )

    def detect(self, req: DetectRequest, deadline: Deadline = NO_DEADLINE) -> DetectResult:
        clf = self.classifiers.get(req.representation)
        if clf is None:
            raise InvalidArgumentError(
                "params.representation",
                f"this server has no model for {req.representation!r}; it serves "
                f"{sorted(self.classifiers)}",
            )
        slot = self._slots.acquire(self.is_light(req), deadline)
        try:
            t0 = time.perf_counter()
            params = replace(req.params, workers=self.threads)
            mb = self.config.max_request_memory_mb
            run = run_detection(
                req.cloud,
                params,
                ImageParams(representation=req.representation),
                req.hand,
                req.region,
                classifier=clf,
                deadline=deadline,
                mirror_average=req.mirror_average,
                budget=None if mb is None else DetectionBudget.megabytes(mb),
            )
        finally:
            self._slots.release(slot)
        grasps = run.candidates.grasps  # sorted best first
        if req.min_score > 0:
            grasps = grasps[grasps.scores >= req.min_score]
        if req.cluster:
            grasps, _ = cluster_grasps(grasps, req.cluster_min_inliers)
        if req.max_grasps:
            grasps = grasps[: req.max_grasps]
        limit = self.config.max_response_bytes
        if limit and len(grasps) * RESPONSE_BYTES_PER_GRASP > limit:
            raise ResourceExhaustedError(
                "params.max_grasps",
                f"{len(grasps)} grasps would make a response of about "
                f"{len(grasps) * RESPONSE_BYTES_PER_GRASP / 2**20:.0f} MiB, more than the "
                f"{limit / 2**20:.0f} MiB a message may hold: set max_grasps (at most "
                f"{limit // RESPONSE_BYTES_PER_GRASP})",
            )
        seconds = {k: float(v) for k, v in run.seconds.items() if v is not None}
        seconds["total"] = time.perf_counter() - t0
        return DetectResult(
            grasps=replace(grasps, frame_id=req.cloud.frame_id),
            points_used=len(run.candidates.prepared.points),
            candidate_count=len(run.candidates.grasps),
            seconds=seconds,
            model=self.model_ids[req.representation]
            + (", mirror-averaged" if req.mirror_average else ""),
            region_points=run.region_points,
            scene=run.scene,
        )
