"""Evaluate a weights file on a dataset split: accuracy, RAHP at 99% precision, PR points."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from services.detection.classifier import GraspClassifier
from services.detection.training.dataset import load_split
from services.detection.training.metrics import summary


def evaluate(
    weights: str | Path | None,
    data_dir: str | Path,
    split: str | None = "test",
    representation: str = "15",
    objects: set[str] | None = None,
    precision: str = "auto",
    expected_sha256: str | None = None,
    mirror_average: bool = False,
) -> dict:
    clf = GraspClassifier.load(weights, representation, precision, expected_sha256)
    data = load_split(data_dir, split, clf.representation, objects)
    scores = clf.score(data.images, mirror_average=mirror_average)
    result = summary(scores, data.labels)
    per_category = {}
    for cat in sorted(set(data.categories)):
        m = data.categories == cat
        s = summary(scores[m], data.labels[m], points=0)
        per_category[cat] = {k: s[k] for k in ("examples", "accuracy", "rahp_99")}
    return {
        "weights": str(weights) if weights else f"default ({clf.representation} channels)",
        "data": str(data_dir),
        "split": split,
        "representation": clf.representation,
        "precision": clf.precision,
        "mirror_average": mirror_average,
        **result,
        "by_category": per_category,
        "objects": len(np.unique(data.objects)),
    }
