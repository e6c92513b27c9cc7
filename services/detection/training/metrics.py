"""Classification metrics of section IV-A: accuracy and recall at high precision (RAHP), plus
RAHP at 95% precision and average precision (the area under the precision-recall steps)."""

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


def average_precision(scores: np.ndarray, labels: np.ndarray) -> float:
    """Sum over the achievable thresholds of precision x the recall gained there."""
    p, r, _ = precision_recall(scores, labels)
    if not labels.astype(bool).any():
        return 0.0
    return float(np.sum(np.diff(np.r_[0.0, r]) * p))


def summary(scores: np.ndarray, labels: np.ndarray, points: int = 50) -> dict:
    p, r, t = precision_recall(scores, labels)
    pick = np.unique(np.linspace(0, len(p) - 1, min(points, len(p))).astype(int))
    return {
        "examples": len(labels),
        "positives": int(labels.sum()),
        "accuracy": float(((scores >= 0.5) == labels.astype(bool)).mean()),
        "rahp_99": recall_at_precision(scores, labels, 0.99),
        "rahp_95": recall_at_precision(scores, labels, 0.95),
        "ap": average_precision(scores, labels),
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


def _weighted_curve(
    w: np.ndarray, y: np.ndarray, order: np.ndarray, last: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float]:
    """(precision, true positives, positives) at each threshold, examples weighted by w."""
    ws, ys = w[order], y[order]
    tp = np.cumsum(ws * ys)[last]
    fp = np.cumsum(ws * ~ys)[last]
    with np.errstate(invalid="ignore", divide="ignore"):
        precision = tp / (tp + fp)
    return precision, tp, float(tp[-1])


def _weighted_rahp(
    w: np.ndarray, y: np.ndarray, order: np.ndarray, last: np.ndarray, precision: float
) -> float:
    p, tp, positives = _weighted_curve(w, y, order, last)
    ok = p >= precision
    return float(tp[ok].max() / positives) if ok.any() and positives > 0 else 0.0


def _weighted_metrics(w, y, order, last, correct) -> tuple[float, float, float, float]:
    """(accuracy, RAHP@99, RAHP@95, AP) with examples weighted by w (a bootstrap draw)."""
    p, tp, positives = _weighted_curve(w, y, order, last)
    if positives <= 0:
        return float((w * correct).sum() / w.sum()), 0.0, 0.0, 0.0
    recall = tp / positives
    p = np.nan_to_num(p)

    def rahp(level: float) -> float:
        ok = p >= level
        return float(recall[ok].max()) if ok.any() else 0.0

    ap = float(np.sum(np.diff(np.r_[0.0, recall]) * p))
    return float((w * correct).sum() / w.sum()), rahp(0.99), rahp(0.95), ap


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
    names = ("accuracy", "rahp_99", "rahp_95", "ap")
    if k < 2:
        return {**{f"{n}_ci95": None for n in names}, "clusters": k}
    if precision != 0.99:
        raise ValueError("the intervals are of RAHP at 99% and 95% precision")
    nets = [_ranked(scores, labels)] + ([_ranked(baseline, labels)] if baseline is not None else [])
    draws = np.empty((len(nets), len(names), samples))
    rng = np.random.default_rng(seed)
    for b in range(samples):
        w = np.bincount(rng.integers(0, k, k), minlength=k).astype(np.float64)[inv]
        for j, (order, last, correct) in enumerate(nets):
            draws[j, :, b] = _weighted_metrics(w, y, order, last, correct)
    q = [(1 - level) / 2, (1 + level) / 2]

    def span(v: np.ndarray) -> list[float]:
        return [float(x) for x in np.quantile(v, q)]

    out: dict = {f"{n}_ci95": span(draws[0, i]) for i, n in enumerate(names)}
    out["clusters"] = k
    if baseline is not None:
        for i, n in enumerate(names):
            out[f"{n}_difference_ci95"] = span(draws[0, i] - draws[1, i])
    return out
