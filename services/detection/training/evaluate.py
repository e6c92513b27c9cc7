"""Evaluate a weights file on a dataset split: accuracy, RAHP at 99% precision, PR points."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from graspd.schema.errors import InvalidArgumentError
from graspd.schema.machine import machine_record
from services.detection.classifier import DEFAULT_WEIGHTS, GraspClassifier
from services.detection.training.dataset import load_split, view_range_text
from services.detection.training.metrics import cluster_bootstrap, summary


def evaluate(
    weights: str | Path | None,
    data_dir: str | Path,
    split: str | None = "test",
    representation: str = "15",
    objects: set[str] | None = None,
    precision: str = "auto",
    expected_sha256: str | None = None,
    mirror_average: bool = False,
    baseline_weights: str | Path | None = None,
    bootstrap: int = 1000,
    views: range | None = None,
    baseline_one_pass: bool = False,
    backend: str = "auto",
    baseline_backend: str | None = None,
    device: str = "cpu",
    baseline_precision: str | None = None,
    ensemble: list[str | Path] | None = None,
) -> dict:
    """Metrics of one net on a split, with 95% intervals from resampling the views (``bootstrap``
    resamples, 0: none); with ``baseline_weights``, also that net's metrics on the same
    examples and the paired differences. The baseline is scored as the net is (mirror averaged
    or not) unless ``baseline_one_pass``, which pairs mirror averaging against one pass, the
    same weights as baseline giving the effect of the averaging alone.

    ``backend`` / ``device``: where the net runs (backends.py). ``baseline_backend`` and
    ``baseline_precision`` run the baseline (by default the same weights as the net) on
    another backend or in another precision, so that a backend is paired against float32
    torch on the same weights and examples.

    ``ensemble``: more weights files whose probabilities are averaged with the net's (an
    ensemble of a few nets, paired against one with ``baseline_weights``)."""
    if isinstance(bootstrap, bool) or not isinstance(bootstrap, int) or bootstrap < 0:
        raise InvalidArgumentError("bootstrap", f"must be an integer >= 0, got {bootstrap!r}")
    clf = GraspClassifier.load(
        weights, representation, precision, expected_sha256, backend=backend, device=device
    )
    data = load_split(data_dir, split, clf.representation, objects, views)
    scores = clf.score(data.images, mirror_average=mirror_average)
    for member in ensemble or ():
        other = GraspClassifier.load(
            member, clf.representation, precision, backend=backend, device=device
        )
        scores = scores + other.score(data.images, mirror_average=mirror_average)
    if ensemble:
        scores = scores / (1 + len(ensemble))
    result = summary(scores, data.labels)
    base_scores = None
    paired = baseline_backend is not None or baseline_precision is not None
    if baseline_weights is None and paired:
        baseline_weights = weights or DEFAULT_WEIGHTS[clf.representation]
    if baseline_weights is not None:
        base = GraspClassifier.load(
            baseline_weights,
            clf.representation,
            baseline_precision or precision,
            backend=baseline_backend or backend,
            device=device,
        )
        base_mirror = mirror_average and not baseline_one_pass
        base_scores = base.score(data.images, mirror_average=base_mirror)
        b = summary(base_scores, data.labels, points=0)
        result["baseline"] = {
            "weights": str(baseline_weights),
            "mirror_average": base_mirror,
            "backend": base.backend,
            "precision": base.precision,
            **{k: b[k] for k in ("accuracy", "rahp_99", "rahp_95", "ap")},
        }
    if bootstrap:
        clusters = np.char.add(np.char.add(data.objects.astype(str), "/"), data.views.astype(str))
        intervals = cluster_bootstrap(scores, data.labels, clusters, base_scores, samples=bootstrap)
        diffs = {k: intervals.pop(k) for k in list(intervals) if "difference" in k}
        intervals["resampled_views"] = intervals.pop("clusters")
        result.update(intervals)
        if base_scores is not None:
            result["baseline"].update(diffs)
        # Beside it, the objects resampled: how the figure would move on other objects.
        by_object = cluster_bootstrap(
            scores, data.labels, data.objects.astype(str), base_scores, samples=bootstrap
        )
        result["resampled_objects"] = by_object.pop("clusters")
        result["objects_ci95"] = {
            k.removesuffix("_ci95"): v for k, v in by_object.items() if "difference" not in k
        }
        if base_scores is not None:
            result["baseline"]["objects_difference_ci95"] = {
                k.removesuffix("_difference_ci95"): v
                for k, v in by_object.items()
                if "difference" in k
            }
    per_category = {}
    for cat in sorted(set(data.categories)):
        m = data.categories == cat
        s = summary(scores[m], data.labels[m], points=0)
        per_category[cat] = {k: s[k] for k in ("examples", "accuracy", "rahp_99", "rahp_95", "ap")}
    return {
        "weights": str(weights) if weights else f"default ({clf.representation} channels)",
        "ensemble": [str(w) for w in ensemble] if ensemble else None,
        "data": str(data_dir),
        "split": split,
        "views": None if views is None else view_range_text(views),
        "representation": clf.representation,
        "precision": clf.precision,
        "backend": clf.backend,
        "device": clf.device,
        "mirror_average": mirror_average,
        **result,
        "by_category": per_category,
        "objects": len(np.unique(data.objects)),
        "weights_sha256": clf.meta["sha256"],
        # The record's manifest: what ran, on what, at which commit.
        "machine": machine_record(),
    }
