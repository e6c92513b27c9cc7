"""graspd beside the reference C++ implementation (atenpas/gpd) on the same cloud.

    python -m benchmarks.reference --gpd PATH/TO/gpd \\
        --cloud examples/scans/table_mug.pcd --num-samples 500 [--threads 2] \\
        [--repeat 3] [--json]

``--gpd`` is the user's own checkout of atenpas/gpd with ``build/detect_grasps`` built in it
(its README: cmake, then ``make gpd_detect_grasps``; nothing of it is part of graspd). Its
``cfg/eigen_params.cfg`` is copied to a temporary file with the sample count, the thread
count and the weights folder set and every plot switched off, and the binary runs on the
cloud ``--repeat`` times. Its stages are parsed from what it prints (normals, candidates,
images, classification, total); "whole" is normals plus its detection total, which is what
graspd's total covers too (voxels, normals, candidates, images, classification). The
reference's checkout may lack ``models/lenet/15channels/params/ip1_weights.bin`` (a large
file): then a seeded random file of the right size stands in, which times the classifier
exactly as the real one would but makes its scores meaningless (the JSON says so).

The two make different numbers of candidates from the same samples, so per-candidate
seconds are printed beside the stage seconds. Medians over the repeats; figures are the
machine's (``cpu``), not a test.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from graspd.schema.machine import benchmark_fields

IP1_FLOATS = 500 * 50 * 12 * 12  # the 15-channel LeNet's first inner product, 500 x 7200
PATTERNS = {
    "normals": r"Calculated \d+ surface normals in ([\d.]+)s",
    "candidates": r"1\. Candidate generation: ([\d.]+)s",
    "images": r"2\. Descriptor extraction: ([\d.]+)s",
    "classify": r"3\. Classification: ([\d.]+)s",
    "detection": r"TOTAL: ([\d.]+)s",
    "num_candidates": r"Created (\d+) images",
}


def reference_config(gpd: Path, num_samples: int, threads: int, params_dir: Path) -> str:
    """The reference's Eigen config with the run's settings and no plotting."""
    text = (gpd / "cfg" / "eigen_params.cfg").read_text()
    values = {
        "hand_geometry_filename": str(gpd / "cfg" / "hand_geometry.cfg"),
        "image_geometry_filename": str(gpd / "cfg" / "image_geometry_15channels.cfg"),
        "weights_file": str(params_dir) + "/",
        "num_samples": str(num_samples),
        "num_threads": str(threads),
    }
    out = []
    for line in text.splitlines():
        key = line.split("=", 1)[0].strip()
        if key in values:
            line = f"{key} = {values[key]}"
        elif key.startswith("plot_"):
            line = f"{key} = 0"
        out.append(line)
    return "\n".join(out) + "\n"


def weights_dir(gpd: Path, tmp: Path) -> tuple[Path, bool]:
    """The 15-channel Eigen weights folder, with a random stand-in for a missing ip1 file."""
    params = gpd / "models" / "lenet" / "15channels" / "params"
    if (params / "ip1_weights.bin").is_file():
        return params, False
    stand_in = tmp / "params"
    shutil.copytree(params, stand_in)
    rng = np.random.default_rng(0)
    rng.uniform(-0.01, 0.01, IP1_FLOATS).astype("<f4").tofile(stand_in / "ip1_weights.bin")
    return stand_in, True


def parse_reference(output: str) -> dict[str, float]:
    got = {}
    for key, pattern in PATTERNS.items():
        m = re.search(pattern, output)
        if m is None:
            raise RuntimeError(f"the reference printed no {key!r} ({pattern}):\n{output[-2000:]}")
        got[key] = float(m.group(1))
    got["whole"] = got["normals"] + got["detection"]
    return got


def run_reference(gpd: Path, cloud: Path, num_samples: int, threads: int, repeat: int) -> dict:
    # make's target gpd_detect_grasps writes build/detect_grasps (its OUTPUT_NAME)
    found = [gpd / "build" / n for n in ("detect_grasps", "gpd_detect_grasps")]
    binary = next((b for b in found if b.is_file()), None)
    if binary is None:
        raise SystemExit(f"no {found[0]}: build the reference first (its README: cmake, make)")
    with tempfile.TemporaryDirectory() as tmp:
        params, stand_in = weights_dir(gpd, Path(tmp))
        cfg = Path(tmp) / "params.cfg"
        cfg.write_text(reference_config(gpd, num_samples, threads, params))
        runs = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            out = subprocess.run(
                [str(binary), str(cfg), str(cloud)],
                capture_output=True,
                text=True,
                timeout=600,
                cwd=tmp,
            )
            wall = time.perf_counter() - t0
            if out.returncode != 0:
                raise RuntimeError(
                    f"the reference failed ({out.returncode}):\n{out.stdout[-2000:]}"
                )
            runs.append({**parse_reference(out.stdout), "process_wall": wall})
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    return {"seconds": med, "runs": runs, "ip1_weights_stand_in": stand_in}


def run_graspd(cloud: Path, num_samples: int, threads: int, repeat: int, backend: str) -> dict:
    from services.detection.classifier import GraspClassifier
    from services.detection.cloud import ViewCloud
    from services.detection.cloud_files import read_points
    from services.detection.params import CandidateParams, ImageParams
    from services.detection.pipeline import run_detection

    view = ViewCloud.create(read_points(cloud))
    clf = GraspClassifier.load(None, "15", backend=backend, threads=threads)
    params = CandidateParams(num_samples=num_samples, seed=0, workers=threads)

    def detect():
        return run_detection(view, params, ImageParams(representation="15"), classifier=clf)

    detect()  # warm-up: libraries, caches, kernels
    runs = [detect() for _ in range(repeat)]
    stages = ("preprocess", "normals", "candidates", "images", "classify", "total")
    med = {s: statistics.median(float(r.seconds[s]) for r in runs) for s in stages}
    med["whole"] = med.pop("total")
    return {
        "seconds": med,
        "num_candidates": len(runs[-1].candidates.grasps),
        "backend": clf.backend,
        "precision": clf.precision,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m benchmarks.reference",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--gpd", required=True, type=Path, help="atenpas/gpd checkout, built")
    p.add_argument("--cloud", required=True, type=Path)
    p.add_argument("--num-samples", type=int, default=500)
    p.add_argument("--threads", type=int, default=0, help="both sides (0: every CPU)")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--backend", default="auto", help="graspd's network backend")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    from services.detection.parallel import resolve_workers

    threads = resolve_workers(args.threads)
    ref = run_reference(
        args.gpd.resolve(), args.cloud.resolve(), args.num_samples, threads, args.repeat
    )
    ours = run_graspd(args.cloud, args.num_samples, threads, args.repeat, args.backend)
    ref_n = int(ref["seconds"].pop("num_candidates"))
    result = {
        "cloud": str(args.cloud),
        "num_samples": args.num_samples,
        "threads": threads,
        "reference": {**ref, "num_candidates": ref_n},
        "graspd": ours,
        "speedup_whole": ref["seconds"]["whole"] / ours["seconds"]["whole"],
        "per_candidate_ms": {
            "reference": 1000 * ref["seconds"]["whole"] / max(ref_n, 1),
            "graspd": 1000 * ours["seconds"]["whole"] / max(ours["num_candidates"], 1),
        },
        **benchmark_fields(),
    }
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"{result['machine']}; {args.cloud}, {args.num_samples} samples, {threads} threads")
    print(f"{'stage':<12}{'reference s':>12}{'graspd s':>10}")
    rs, gs = ref["seconds"], ours["seconds"]
    for stage in ("normals", "candidates", "images", "classify", "whole"):
        print(f"{stage:<12}{rs[stage]:>12.3f}{gs[stage]:>10.3f}")
    print(
        f"candidates: reference {ref_n}, graspd {ours['num_candidates']} "
        f"({ours['backend']} {ours['precision']}); whole detection "
        f"{result['speedup_whole']:.1f}x faster; per candidate "
        f"{result['per_candidate_ms']['reference']:.2f} ms against "
        f"{result['per_candidate_ms']['graspd']:.2f} ms"
    )
    if ref["ip1_weights_stand_in"]:
        print(
            "(the reference's ip1 weights were a random stand-in: its timings hold, its "
            "scores do not)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
