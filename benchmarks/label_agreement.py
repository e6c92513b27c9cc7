"""How stable each training label is: the same candidates labelled on independent samplings of
the same mesh surface.

For each object and view, candidates are sampled on a noisy two-sensor view as the dataset
generator does (every candidate the palm model allows, before balancing), then labelled on K
surface samplings (seeds 0..K-1) under each label ("pairwise", today's; "reference", the
reference implementation's full-antipodal test) and sample spacing. Reported per variant:
the mean agreement between two samplings, the share of candidates the K samplings dispute,
the positive share, and the agreement of the K samplings' majority with seed 0.

    python -m benchmarks.label_agreement --objects train --views 2 --samplings 3 --json out.json
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from graspd.schema.files import write_atomic
from graspd.schema.machine import benchmark_fields
from services.common.objects import load_mesh, resolve_object_set
from services.detection.candidates import sample_grasp_candidates
from services.detection.hand import HandGeometry
from services.detection.params import CandidateParams
from services.detection.training.antipodal import (
    AntipodalParams,
    MeshSurface,
    ReferenceParams,
    label_candidates,
)
from services.detection.training.dataset import skip_reason
from services.detection.training.views import NoiseModel, stereo_view_cloud

VARIANTS = {
    "pairwise, 1.5 mm samples": ("pairwise", AntipodalParams()),
    "reference, 1.5 mm samples": (
        "reference",
        replace(ReferenceParams(), sample_spacing_m=0.0015, max_samples=120_000),
    ),
    "reference, 1.0 mm samples": (
        "reference",
        replace(ReferenceParams(), sample_spacing_m=0.001, max_samples=300_000),
    ),
}


def candidates_of(mesh, seed: list[int], samples: int, hand: HandGeometry):
    rng = np.random.default_rng(seed)
    cloud = stereo_view_cloud(mesh, rng, NoiseModel())
    params = CandidateParams(
        num_samples=samples,
        seed=int(rng.integers(2**31)),
        workers=1,
        check_behind_hand=False,
        min_aperture=None,
        max_aperture=None,
    )
    return sample_grasp_candidates(cloud, hand, params).grasps


def _balanced(seed0: np.ndarray, seed: int) -> np.ndarray:
    """A mask of the seed-0 positives and as many seed-0 negatives, drawn at random."""
    rng = np.random.default_rng([seed, len(seed0), int(seed0.sum())])
    pos, neg = np.flatnonzero(seed0), np.flatnonzero(~seed0)
    n = min(len(pos), len(neg))
    mask = np.zeros(len(seed0), dtype=bool)
    mask[rng.choice(pos, n, replace=False)] = True
    mask[rng.choice(neg, n, replace=False)] = True
    return mask


def measure(objects, views: int, samplings: int, samples: int, seed: int) -> dict:
    hand = HandGeometry()
    labels = {k: [] for k in VARIANTS}  # per variant: (K, n) arrays, one per view
    skipped = {}
    for obj in objects:
        mesh = load_mesh(obj)
        reason = skip_reason(mesh, hand)
        if reason is not None:
            skipped[obj.name] = reason
            continue
        surfaces = {
            (k, s): MeshSurface.from_trimesh(mesh, params, seed=s)
            for k, (_, params) in VARIANTS.items()
            for s in range(samplings)
        }
        for v in range(views):
            digest = hashlib.sha256(obj.name.encode()).digest()
            view_seed = [seed, int.from_bytes(digest[:4], "little"), v]
            grasps = candidates_of(mesh, view_seed, samples, hand)
            if not len(grasps):
                continue
            for k, (label, params) in VARIANTS.items():
                labels[k].append(
                    np.stack(
                        [
                            label_candidates(grasps, surfaces[(k, s)], hand, label, params)
                            for s in range(samplings)
                        ]
                    )
                )
    rows = {}
    for k, parts in labels.items():
        balanced = np.concatenate([_balanced(p[0], seed) for p in parts])
        all_ = np.concatenate(parts, axis=1)  # (K, N)
        combos = list(itertools.combinations(range(samplings), 2))
        pairs = [float((all_[a] == all_[b]).mean()) for a, b in combos]
        majority = all_.mean(axis=0) > 0.5
        rows[k] = {
            "candidates": int(all_.shape[1]),
            "pair_agreement_mean": float(np.mean(pairs)),
            "pair_agreement_min": float(np.min(pairs)),
            "disputed_share": float((all_.min(axis=0) != all_.max(axis=0)).mean()),
            "positive_share": float(all_[0].mean()),
            "majority_vs_seed0": float((majority == all_[0]).mean()),
            # as a dataset stores them: per view, the seed-0 positives and as many negatives
            "balanced_examples": int(balanced.sum()),
            "balanced_pair_agreement_mean": float(
                np.mean([(all_[a] == all_[b])[balanced].mean() for a, b in combos])
            ),
            "balanced_disputed_share": float(
                (all_.min(axis=0) != all_.max(axis=0))[balanced].mean()
            ),
        }
        if samplings >= 3:
            # The generator's --label-samplings K-1: keep what samplings 0..K-2 agree on, and
            # compare it with sampling K-1, which took no part in the choice.
            kept = (all_[: samplings - 1] == all_[0]).all(axis=0)
            same = all_[samplings - 1] == all_[0]
            rows[k].update(
                {
                    "kept_after_dropping": float(kept.mean()),
                    "heldout_agreement_after_dropping": float(same[kept].mean()),
                    "balanced_kept_after_dropping": float(kept[balanced].mean()),
                    "balanced_heldout_agreement_after_dropping": float(
                        same[kept & balanced].mean()
                    ),
                }
            )
    return {"variants": rows, "skipped": skipped, "objects": len(objects) - len(skipped)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--objects", default="train", help="train, test, cad or names")
    ap.add_argument("--views", type=int, default=2)
    ap.add_argument("--samplings", type=int, default=3, help="independent surface samplings")
    ap.add_argument("--samples", type=int, default=60, help="candidate samples per view")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--limit", type=int, default=0, help="first N objects only (0: all)")
    ap.add_argument("--json", help="write the figures here")
    a = ap.parse_args(argv)
    objects = resolve_object_set(a.objects)
    if a.limit:
        objects = objects[: a.limit]
    t0 = time.perf_counter()
    doc = measure(objects, a.views, a.samplings, a.samples, a.seed)
    doc["seconds"] = round(time.perf_counter() - t0, 1)
    doc["manifest"] = {"config": vars(a), **benchmark_fields()}
    print(f"{doc['objects']} objects, {a.views} views each, {a.samplings} surface samplings")
    print(
        f"{'variant':28s} {'cands':>6s} {'agree':>7s} {'min':>7s} {'disputed':>8s} "
        f"{'pos':>6s} {'balanced':>8s} {'agree':>7s} {'disputed':>8s}"
    )
    for k, r in doc["variants"].items():
        print(
            f"{k:28s} {r['candidates']:6d} {r['pair_agreement_mean']:7.4f} "
            f"{r['pair_agreement_min']:7.4f} {r['disputed_share']:8.4f} "
            f"{r['positive_share']:6.3f} {r['balanced_examples']:8d} "
            f"{r['balanced_pair_agreement_mean']:7.4f} {r['balanced_disputed_share']:8.4f}"
        )
    if a.samplings >= 3:
        print(
            f"dropping what samplings 0-{a.samplings - 2} dispute, against sampling "
            f"{a.samplings - 1}:"
        )
        for k, r in doc["variants"].items():
            print(
                f"{k:28s} kept {r['kept_after_dropping']:.4f} agree "
                f"{r['heldout_agreement_after_dropping']:.4f}; balanced kept "
                f"{r['balanced_kept_after_dropping']:.4f} agree "
                f"{r['balanced_heldout_agreement_after_dropping']:.4f}"
            )
    if a.json:
        write_atomic(Path(a.json), json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
