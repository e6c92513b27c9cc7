"""How the antipodal labels move with their tolerances, and where the classifier's confident
errors sit among them.

RAHP at 99% precision is set by the negatives the network scores highest. This relabels a
dataset's stored candidates (their poses are in each shard) against the full mesh under
variants of the label's parameters and reports, per variant: agreement with the stored labels,
the share of positives, the shipped (or given) network's RAHP against the variant's labels,
and how many of the "confident negatives" (stored negatives scored above the median stored
positive) the variant calls positive. The default variant must reproduce the stored labels
exactly (printed as a check).

    python -m benchmarks.label_sensitivity --data data/test_objects --split all --json out.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import h5py
import numpy as np

from graspd.schema.files import write_atomic
from graspd.schema.machine import benchmark_fields
from services.common.objects import load_mesh, resolve_object_set
from services.detection.classifier import GraspClassifier
from services.detection.grasps import Grasps
from services.detection.hand import HandGeometry
from services.detection.training.antipodal import AntipodalParams, MeshSurface, antipodal_labels
from services.detection.training.metrics import recall_at_precision

BASE = AntipodalParams()
FINE = replace(BASE, sample_spacing_m=0.00075, max_samples=1_000_000)
# name -> (parameters, surface sampling seed); the dataset's labels are seed 0 (dataset.py)
VARIANTS: dict[str, tuple[AntipodalParams, int]] = {
    "default (stored)": (BASE, 0),
    "surface resampled (seed 1)": (BASE, 1),
    "contact band 3 mm": (replace(BASE, contact_band_m=0.003), 0),
    "contact band 4 mm": (replace(BASE, contact_band_m=0.004), 0),
    "co-linearity cells 1 mm": (replace(BASE, colinearity_m=0.001), 0),
    "co-linearity cells 4 mm": (replace(BASE, colinearity_m=0.004), 0),
    "normals within 10 deg": (replace(BASE, normal_tolerance_deg=10.0), 0),
    "normals within 20 deg": (replace(BASE, normal_tolerance_deg=20.0), 0),
    "perturbation 2 mm (band and cells 4 mm)": (replace(BASE, perturbation_m=0.002), 0),
    "surface samples 0.75 mm apart": (FINE, 0),
    "surface samples 0.75 mm apart, resampled (seed 1)": (FINE, 1),
}


def _shards(data: Path, split: str | None, objects: set[str] | None):
    for path in sorted(data.glob("*.h5")):
        with h5py.File(path, "r") as f:
            s = json.loads(f.attrs["summary"])
            if (split and s["split"] != split) or (objects and s["object"] not in objects):
                continue
            if not len(f["labels"]):
                continue
            yield (
                s["object"],
                f["images"][...],
                f["labels"][...].astype(bool),
                Grasps(
                    f["positions"][...].astype(np.float64),
                    f["rotations"][...].astype(np.float64),
                    f["widths"][...].astype(np.float64),
                ),
            )


def relabel(data: Path, split: str | None, objects: set[str] | None, weights: str | None):
    clf = GraspClassifier.load(weights, "15")
    hand = HandGeometry()
    surfaces: dict[tuple[str, float, int], MeshSurface] = {}
    stored, scores, names = [], [], []
    variant_labels: dict[str, list[np.ndarray]] = {k: [] for k in VARIANTS}
    for name, images, labels, grasps in _shards(data, split, objects):
        if not any(key[0] == name for key in surfaces):
            surfaces.clear()  # shards come object by object: one mesh at a time
            mesh = load_mesh(resolve_object_set(name)[0])
            for params, seed in VARIANTS.values():
                at = (name, params.sample_spacing_m, seed)
                if at not in surfaces:
                    surfaces[at] = MeshSurface.from_trimesh(mesh, params, seed=seed)
        for key, (params, seed) in VARIANTS.items():
            surface = surfaces[(name, params.sample_spacing_m, seed)]
            variant_labels[key].append(antipodal_labels(grasps, surface, hand, params))
        stored.append(labels)
        scores.append(clf.score(images))
        names.append(np.full(len(labels), name, dtype=object))
    if not stored:
        raise SystemExit(f"no examples in {data} (split {split})")
    return (
        np.concatenate(stored),
        np.concatenate(scores),
        np.concatenate(names),
        {k: np.concatenate(v) for k, v in variant_labels.items()},
    )


def report(stored, scores, labels_by_variant) -> dict:
    median_pos = float(np.median(scores[stored]))
    confident_neg = ~stored & (scores > median_pos)
    rows = {}
    for key, labels in labels_by_variant.items():
        rows[key] = {
            "agreement": float((labels == stored).mean()),
            "positive_share": float(labels.mean()),
            "rahp_99": recall_at_precision(scores, labels),
            "accuracy": float(((scores > 0.5) == labels).mean()),
            "confident_negatives_now_positive": int((labels & confident_neg).sum()),
        }
    # how stable the label is under sampling the same mesh surface again, per spacing
    pairs = {
        "1.5 mm": ("default (stored)", "surface resampled (seed 1)"),
        "0.75 mm": (
            "surface samples 0.75 mm apart",
            "surface samples 0.75 mm apart, resampled (seed 1)",
        ),
    }
    resampling = {
        k: float((labels_by_variant[a] == labels_by_variant[b]).mean())
        for k, (a, b) in pairs.items()
    }
    return {
        "resampling_agreement": resampling,
        "examples": len(stored),
        "confident_negatives": int(confident_neg.sum()),
        "median_positive_score": median_pos,
        "variants": rows,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", required=True, help="dataset folder (graspd dataset generate)")
    ap.add_argument("--split", default="test", help="train, test or all (default: test)")
    ap.add_argument("--weights", help="15-channel weights (default: the shipped ones)")
    ap.add_argument("--objects", help="comma-separated object names (default: all)")
    ap.add_argument("--json", help="write the report here too")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    split = None if a.split == "all" else a.split
    objects = set(a.objects.split(",")) if a.objects else None
    stored, scores, names, by_variant = relabel(Path(a.data), split, objects, a.weights)
    doc = report(stored, scores, by_variant)
    doc.update(
        data=a.data,
        split=a.split,
        weights=a.weights or "shipped",
        objects=len(np.unique(names)),
        seconds=round(time.perf_counter() - t0, 1),
    )
    print(
        f"{doc['examples']} examples of {doc['objects']} objects; {doc['confident_negatives']} "
        f"confident negatives (stored negatives scored above the median positive, "
        f"{doc['median_positive_score']:.3f})"
    )
    head = ("variant", "agree", "pos", "acc", "rahp99", "conf.neg->pos")
    print(f"{head[0]:50s} {head[1]:>7s} {head[2]:>6s} {head[3]:>6s} {head[4]:>7s} {head[5]:>13s}")
    for key, r in doc["variants"].items():
        print(
            f"{key:50s} {r['agreement']:7.4f} {r['positive_share']:6.3f} {r['accuracy']:6.3f} "
            f"{r['rahp_99']:7.3f} {r['confident_negatives_now_positive']:13d}"
        )
    print(
        "the same surface sampled again (seeds 0 and 1) agrees on: "
        + ", ".join(f"{v:.4f} at {k}" for k, v in doc["resampling_agreement"].items())
    )
    if doc["variants"]["default (stored)"]["agreement"] != 1.0:
        print("WARNING: the default variant does not reproduce the stored labels", file=sys.stderr)
    if a.json:
        doc["manifest"] = {"config": {k: str(v) for k, v in vars(a).items()}, **benchmark_fields()}
        write_atomic(Path(a.json), json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
