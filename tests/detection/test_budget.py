"""A detection's memory budget: chunked runs give today's grasps exactly, a sample or a
request too big for the budget is refused by field, and deadlines stop work between chunks."""

from __future__ import annotations

import numpy as np
import pytest

from graspd.schema.errors import DeadlineExceededError, ResourceExhaustedError
from services.common.deadline import Deadline
from services.detection.budget import DetectionBudget, split_by_cost
from services.detection.candidates import candidate_chunks, search_inputs
from services.detection.classifier import GraspClassifier
from services.detection.cloud import ViewCloud
from services.detection.cloud_files import read_points
from services.detection.hand import HandGeometry
from services.detection.params import CandidateParams
from services.detection.pipeline import run_detection
from tests.paths import SCANS


@pytest.fixture(scope="module")
def table_mug():
    return ViewCloud.create(read_points(SCANS / "table_mug.pcd"))


@pytest.fixture(scope="module")
def classifier():
    # A fixed backend and batch size: the chunked run must feed the net the same batches.
    return GraspClassifier.load(None, "15", "float32", backend="torch")


def test_split_by_cost_keeps_runs_under_the_limit():
    costs = np.array([3, 3, 3, 9, 1, 1, 1])
    assert split_by_cost(costs, 6) == [(0, 2), (2, 3), (3, 4), (4, 7)]
    assert split_by_cost(costs, 100) == [(0, 7)]
    assert split_by_cost(np.array([], dtype=np.int64), 5) == []


@pytest.mark.parametrize("megabytes", [60, 120])
def test_a_chunked_detection_equals_the_unchunked_one(table_mug, classifier, megabytes):
    params = CandidateParams(num_samples=300, seed=1)
    whole = run_detection(table_mug, params, classifier=classifier)
    budget = DetectionBudget.megabytes(megabytes)
    inputs = search_inputs(table_mug, params)
    chunks = list(candidate_chunks(inputs, HandGeometry(), params, budget=budget))
    assert len(chunks) > 1  # the budget really cut the samples
    parts = run_detection(table_mug, params, classifier=classifier, budget=budget)
    a, b = whole.candidates.grasps, parts.candidates.grasps
    assert len(a) == len(b) == sum(len(c.grasps) for c in chunks) > 100
    for name in ("positions", "rotations", "widths", "scores", "sample_points"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert np.array_equal(whole.candidates.orientation, parts.candidates.orientation)
    assert parts.images is None and whole.images.shape[0] == len(a)


def test_a_sample_with_too_many_points_in_reach_is_refused_by_field():
    rng = np.random.default_rng(0)
    points = rng.uniform(-0.05, 0.05, (60_000, 3))
    points[:, 2] += 0.6
    dense = ViewCloud.create(points)
    params = CandidateParams(num_samples=50, seed=0, num_orientations=64, voxel_size=0.001)
    with pytest.raises(ResourceExhaustedError) as info:
        run_detection(dense, params, budget=DetectionBudget.megabytes(64))
    assert info.value.field == "cloud" and "within the hand's reach" in str(info.value)


def test_a_request_whose_fixed_part_exceeds_the_budget_is_refused_before_any_work(table_mug):
    params = CandidateParams(num_samples=20_000, num_orientations=64)
    with pytest.raises(ResourceExhaustedError) as info:
        run_detection(table_mug, params, budget=DetectionBudget.megabytes(100))
    assert info.value.field == "params.num_samples"
    with pytest.raises(ResourceExhaustedError) as info:
        run_detection(table_mug, CandidateParams(), budget=DetectionBudget.megabytes(10))
    assert info.value.field == "cloud"


def test_a_passed_deadline_stops_the_chunks(table_mug, classifier):
    params = CandidateParams(num_samples=300, seed=1)
    with pytest.raises(DeadlineExceededError):
        run_detection(
            table_mug,
            params,
            classifier=classifier,
            deadline=Deadline.after(0.0),
            budget=DetectionBudget.megabytes(60),
        )


def test_a_deadline_is_capped_by_the_service_maximum():
    free = Deadline()
    assert free.capped(5.0).remaining() == pytest.approx(5.0, abs=0.1)
    near = Deadline.after(1.0)
    assert near.capped(5.0).remaining() == pytest.approx(1.0, abs=0.1)
    assert free.capped(None).remaining() is None
