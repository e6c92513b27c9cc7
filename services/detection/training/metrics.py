"""Classification metrics of section IV-A: accuracy and recall at high precision (RAHP)."""

from __future__ import annotations

import numpy as np


def precision_recall(
    scores: np.ndarray, labels: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Precision and recall when accepting every example scoring >= each threshold."""
    order = np.argsort(-scores, kind="stable")
    s, y = scores[order], labels[order].astype(bool)
    tp = np.cumsum(y)
    fp = np.cumsum(~y)
    # Only thresholds between distinct scores are achievable.
    last = np.r_[np.flatnonzero(np.diff(s) != 0), len(s) - 1]
    positives = max(int(y.sum()), 1)
    precision = tp[last] / (tp[last] + fp[last])
    recall = tp[last] / positives
    return precision, recall, s[last]


def recall_at_precision(scores: np.ndarray, labels: np.ndarray, precision: float = 0.99) -> float:
    p, r, _ = precision_recall(scores, labels)
    ok = p >= precision
    return float(r[ok].max()) if ok.any() else 0.0


def summary(scores: np.ndarray, labels: np.ndarray, points: int = 50) -> dict:
    p, r, t = precision_recall(scores, labels)
    pick = np.unique(np.linspace(0, len(p) - 1, min(points, len(p))).astype(int))
    return {
        "examples": len(labels),
        "positives": int(labels.sum()),
        "accuracy": float(((scores >= 0.5) == labels.astype(bool)).mean()),
        "rahp_99": recall_at_precision(scores, labels, 0.99),
        "pr_points": [
            {"threshold": float(t[i]), "precision": float(p[i]), "recall": float(r[i])}
            for i in pick
        ],
    }


def _ranked(scores: np.ndarray, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(order, last, correct): the examples best first, the last index of each distinct score
    in that order (the achievable thresholds), and which examples 0.5 classifies right."""
    order = np.argsort(-scores, kind="stable")
    s = scores[order]
    last = np.r_[np.flatnonzero(np.diff(s) != 0), len(s) - 1]
    correct = (scores >= 0.5) == labels.astype(bool)
    return order, last, correct


def _weighted_rahp(
    w: np.ndarray, y: np.ndarray, order: np.ndarray, last: np.ndarray, precision: float
) -> float:
    ws, ys = w[order], y[order]
    tp = np.cumsum(ws * ys)[last]
    fp = np.cumsum(ws * ~ys)[last]
    positives = tp[-1]
    with np.errstate(invalid="ignore", divide="ignore"):
        ok = tp / (tp + fp) >= precision
    return float(tp[ok].max() / positives) if ok.any() and positives > 0 else 0.0


def cluster_bootstrap(
    scores: np.ndarray,
    labels: np.ndarray,
    clusters: np.ndarray,
    baseline: np.ndarray | None = None,
    samples: int = 1000,
    seed: int = 0,
    precision: float = 0.99,
    level: float = 0.95,
) -> dict:
    """95% intervals of accuracy and RAHP under resampling ``clusters`` (one id per example)
    with replacement, and, with ``baseline`` (another net's scores of the same examples), of
    the paired differences scores minus baseline.

    Why clusters: the candidates of one view share its cloud, its noise and its object, so
    they are not independent draws; the views are (each its own direction and noise seed).
    RAHP at 99% precision rests on the few negatives scored highest, so it swings far more
    than accuracy (10-15 points between evaluations during training, docs/training.md)."""
    y = labels.astype(bool)
    _, inv = np.unique(clusters, return_inverse=True)
    k = int(inv.max()) + 1 if len(inv) else 0
    if k < 2:
        return {"accuracy_ci95": None, "rahp_99_ci95": None, "clusters": k}
    nets = [_ranked(scores, labels)] + ([_ranked(baseline, labels)] if baseline is not None else [])
    acc = np.empty((len(nets), samples))
    rahp = np.empty((len(nets), samples))
    rng = np.random.default_rng(seed)
    for b in range(samples):
        w = np.bincount(rng.integers(0, k, k), minlength=k).astype(np.float64)[inv]
        total = w.sum()
        for j, (order, last, correct) in enumerate(nets):
            acc[j, b] = (w * correct).sum() / total
            rahp[j, b] = _weighted_rahp(w, y, order, last, precision)
    q = [(1 - level) / 2, (1 + level) / 2]

    def span(v: np.ndarray) -> list[float]:
        return [float(x) for x in np.quantile(v, q)]

    out = {"accuracy_ci95": span(acc[0]), "rahp_99_ci95": span(rahp[0]), "clusters": k}
    if baseline is not None:
        out["accuracy_difference_ci95"] = span(acc[0] - acc[1])
        out["rahp_99_difference_ci95"] = span(rahp[0] - rahp[1])
    return out
