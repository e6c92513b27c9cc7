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


def test_average_precision_and_rahp_95_on_rankings_whose_answer_is_known():
    from services.detection.training.metrics import average_precision, summary

    labels = np.array([1, 1, 0, 1, 0, 0])
    perfect = np.array([0.9, 0.8, 0.3, 0.7, 0.2, 0.1])
    assert average_precision(perfect, labels) == 1.0
    # ranked 1, 0, 1, 1, 0, 0: AP = (1/3)(1 + 2/3 + 3/4); at 95% precision only the first
    mixed = np.array([0.9, 0.6, 0.8, 0.5, 0.2, 0.1])
    assert abs(average_precision(mixed, labels) - (1 + 2 / 3 + 3 / 4) / 3) < 1e-12
    s = summary(mixed, labels)
    assert s["rahp_95"] == 1 / 3 and s["rahp_99"] == 1 / 3
    assert s["ap"] == average_precision(mixed, labels)


def test_unit_weights_give_the_plain_metrics():
    from services.detection.training.metrics import _weighted_metrics, summary

    scores, labels, _ = scored_views(40, 25, 0.35, 3)
    order, last, correct = _ranked(scores, labels)
    acc, r99, r95, ap = _weighted_metrics(np.ones(len(scores)), labels.astype(bool), order, last,
                                          correct)  # fmt: skip
    s = summary(scores, labels)
    assert (acc, r99, r95) == (s["accuracy"], s["rahp_99"], s["rahp_95"])
    assert abs(ap - s["ap"]) < 1e-12
    boot = cluster_bootstrap(scores, labels, np.repeat(np.arange(40), 25), samples=200)
    for name in ("rahp_95", "ap"):
        assert boot[f"{name}_ci95"][0] <= s[name] <= boot[f"{name}_ci95"][1]
