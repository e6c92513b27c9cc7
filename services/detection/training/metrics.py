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
