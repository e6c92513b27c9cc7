"""Detection benchmark: stage timings on a point-cloud file.

    python -m benchmarks.detection --cloud examples/scans/table_mug.pcd \\
        --num-samples 500 [--channels 15|12|3|kappler] [--viewpoint X Y Z ...] \\
        [--backend auto|torch|openvino] [--precision auto|float32|bfloat16] --json

Prints one JSON object: cloud sizes, candidate count and the median seconds per stage over
--repeat runs (after one warm-up run that loads libraries and builds caches). ``classify`` is
the LeNet's time on the candidates' images with the shipped weights for --channels (or
--weights); null with --no-classify or when no weights exist for that representation.
``backend``, ``precision`` and ``device`` say where the network ran, ``cpu`` the machine
(model and instruction sets) and ``versions`` the packages: timings compare only on one
machine. ``--backend torch --precision float32`` is the plain-torch baseline.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys

import numpy as np

from graspd.cli.arguments import add_viewpoint_argument
from graspd.schema.machine import benchmark_fields
from services.detection.cloud import ViewCloud
from services.detection.cloud_files import read_points
from services.detection.parallel import resolve_workers
from services.detection.params import REPRESENTATIONS, CandidateParams, ImageParams
from services.detection.pipeline import STAGES, run_detection


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="python -m benchmarks.detection",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--cloud", required=True, help="PCD or PLY file")
    p.add_argument("--num-samples", type=int, default=500)
    p.add_argument("--channels", choices=REPRESENTATIONS, default="15")
    add_viewpoint_argument(p)
    p.add_argument(
        "--no-behind-check",
        action="store_true",
        help="keep hands with points behind the base (the palm slab only, as before 2026-12-13)",
    )
    p.add_argument(
        "--max-aperture",
        type=float,
        default=0.085,
        help="widest grasp kept, m (default: the reference's 0.085; 0: no bound)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=0, help="threads (0: one per CPU)")
    p.add_argument("--repeat", type=int, default=3, help="timed runs (median reported)")
    p.add_argument("--weights", help="classifier weights (default: the shipped ones, if any)")
    p.add_argument("--no-classify", action="store_true", help="stop after the images")
    p.add_argument(
        "--mirror-average",
        action="store_true",
        help="score each candidate as the mean over its image and its three mirror images",
    )
    p.add_argument("--backend", choices=("auto", "torch", "openvino"), default="auto")
    p.add_argument("--precision", choices=("auto", "float32", "bfloat16", "int8"), default="auto")
    p.add_argument("--device", choices=("auto", "cpu", "cuda"), default="auto")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    points = read_points(args.cloud)
    viewpoints = np.array(args.viewpoint) if args.viewpoint else None
    cloud = ViewCloud.create(points, viewpoints=viewpoints)
    params = CandidateParams(
        num_samples=args.num_samples,
        seed=args.seed,
        workers=args.workers,
        check_behind_hand=not args.no_behind_check,
        max_aperture=args.max_aperture or None,
    )
    image_params = ImageParams(representation=args.channels)
    classifier = None
    if not args.no_classify:
        from services.detection.classifier import DEFAULT_WEIGHTS, GraspClassifier

        default = DEFAULT_WEIGHTS.get(args.channels)
        if args.weights or (default is not None and default.is_file()):
            classifier = GraspClassifier.load(
                args.weights,
                args.channels,
                args.precision,
                backend=args.backend,
                device=args.device,
                threads=resolve_workers(args.workers),
            )

    def detect():
        return run_detection(
            cloud, params, image_params, classifier=classifier, mirror_average=args.mirror_average
        )

    detect()  # warm-up
    runs = [detect() for _ in range(max(1, args.repeat))]
    seconds: dict[str, float | None] = {}
    for stage in (*STAGES, "total"):
        values = [r.seconds[stage] for r in runs]
        seconds[stage] = None if any(v is None for v in values) else statistics.median(values)
    last = runs[-1]
    result = {
        "cloud": args.cloud,
        "points_in": len(points),
        "points_after_voxel": len(last.candidates.prepared.points),
        "num_samples": int(last.candidates.num_samples),
        "num_candidates": len(last.candidates.grasps),
        "channels": args.channels,
        "mirror_average": args.mirror_average,
        "seconds": seconds,
        "candidates_plus_images_s": seconds["candidates"] + seconds["images"],
        "total_runs_s": [r.seconds["total"] for r in runs],
        "backend": classifier.backend if classifier else None,
        "precision": classifier.precision if classifier else None,
        "device": classifier.device if classifier else None,
        "workers": resolve_workers(args.workers),
        **benchmark_fields(),
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{result['machine']}; network: {result['backend']} {result['precision']}")
        print(
            f"{args.cloud}: {result['points_in']} points, {result['points_after_voxel']} "
            f"after voxels, {result['num_candidates']} candidates from "
            f"{result['num_samples']} samples ({args.channels} channels)"
        )
        for stage, value in seconds.items():
            print(f"  {stage:<11} {'-' if value is None else f'{value:.3f} s'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
