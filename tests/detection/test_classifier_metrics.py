"""Accuracy and RAHP with intervals from resampling views (training/metrics.py)."""

from __future__ import annotations

import numpy as np

from services.detection.training.metrics import (
    _ranked,
    _weighted_rahp,
    cluster_bootstrap,
    recall_at_precision,
)


def scored_views(views: int, per_view: int, noise: float, seed: int):
    rng = np.random.default_rng(seed)
    labels = rng.integers(0, 2, views * per_view)
    scores = np.clip(labels + rng.normal(0, noise, len(labels)), 0, 1) * 0.98 + 0.01
    clusters = np.repeat(np.arange(views), per_view)
    return scores, labels, clusters


def test_unit_weights_give_the_plain_rahp():
    scores, labels, _ = scored_views(40, 25, 0.35, 0)
    order, last, _ = _ranked(scores, labels)
    w = np.ones(len(scores))
    assert _weighted_rahp(w, labels.astype(bool), order, last, 0.99) == recall_at_precision(
        scores, labels, 0.99
    )
    # doubling every weight changes nothing; ties share a threshold as in precision_recall
    assert _weighted_rahp(2 * w, labels.astype(bool), order, last, 0.99) == recall_at_precision(
        scores, labels, 0.99
    )


def test_intervals_hold_the_estimate_narrow_with_views_and_are_seeded():
    scores, labels, clusters = scored_views(40, 25, 0.35, 1)
    few = cluster_bootstrap(scores, labels, clusters, samples=300)
    acc = float(((scores >= 0.5) == labels.astype(bool)).mean())
    assert few["accuracy_ci95"][0] <= acc <= few["accuracy_ci95"][1]
    rahp = recall_at_precision(scores, labels, 0.99)
    assert few["rahp_99_ci95"][0] <= rahp <= few["rahp_99_ci95"][1]
    assert cluster_bootstrap(scores, labels, clusters, samples=300) == few
    s2, l2, c2 = scored_views(640, 25, 0.35, 1)
    many = cluster_bootstrap(s2, l2, c2, samples=300)
    width = np.diff(few["accuracy_ci95"])[0]
    assert np.diff(many["accuracy_ci95"])[0] < 0.5 * width
    assert cluster_bootstrap(scores, labels, np.zeros(len(scores)))["accuracy_ci95"] is None


def test_a_better_net_shows_as_a_positive_paired_difference():
    scores, labels, clusters = scored_views(80, 25, 0.45, 2)
    better = np.where(labels == 1, 0.5 + 0.5 * scores, 0.5 * scores)  # every example right
    d = cluster_bootstrap(better, labels, clusters, baseline=scores, samples=300)
    assert d["accuracy_difference_ci95"][0] > 0
    assert d["rahp_99_difference_ci95"][0] > 0
    same = cluster_bootstrap(scores, labels, clusters, baseline=scores, samples=100)
    assert same["rahp_99_difference_ci95"] == [0.0, 0.0]
