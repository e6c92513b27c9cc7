"""The ``graspd`` command.

graspd demo                     detection on a real scan (or a synthetic scene), best first
graspd candidates SCAN.pcd      grasp candidates of a point-cloud file, as a table or JSON
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

from services.common.errors import InvalidArgumentError
from services.common.files import write_atomic
from services.detection.cloud import ViewCloud
from services.detection.cloud_files import read_points
from services.detection.params import REPRESENTATIONS, CandidateParams, ImageParams
from services.detection.pipeline import DetectionRun, run_detection

_REPO = Path(__file__).resolve().parents[3]
DEMO_SCAN = _REPO.parent / "shared" / "data" / "real-scans" / "table_mug.pcd"


def candidates_json(run: DetectionRun) -> list[dict]:
    g = run.candidates.grasps
    held = run.points_held
    quats = g.quaternions
    return [
        {
            "position": g.positions[i].tolist(),
            "quaternion": dict(zip("xyzw", quats[i].tolist(), strict=True)),
            "approach": g.approaches[i].tolist(),
            "binormal": g.binormals[i].tolist(),
            "axis": g.axes[i].tolist(),
            "width_m": float(g.widths[i]),
            "score": None if np.isnan(g.scores[i]) else float(g.scores[i]),
            "sample_point": g.sample_points[i].tolist(),
            "points_between_fingers": int(held[i]),
        }
        for i in range(len(g))
    ]


def _print_table(run: DetectionRun, top: int) -> None:
    g = run.candidates.grasps
    held = run.points_held
    # No classifier has scored these yet: list those holding the most points first, a plain
    # geometric order, not a grasp quality.
    order = np.lexsort((np.arange(len(g)), -held))[:top]
    print(f"{'#':>3}  {'position (m)':<26} {'approach':<22} {'width':>7} {'points':>6}")
    for rank, i in enumerate(order, 1):
        p = " ".join(f"{v:+.3f}" for v in g.positions[i])
        a = " ".join(f"{v:+.2f}" for v in g.approaches[i])
        print(f"{rank:>3}  {p:<26} {a:<22} {g.widths[i] * 100:5.1f}cm {held[i]:>6}")


def _summary(run: DetectionRun, label: str) -> None:
    cs = run.candidates
    s = run.seconds
    print(
        f"{label}: {len(cs.prepared.voxel_of_input)} points, {len(cs.prepared.points)} after "
        f"3 mm voxels; {len(cs.grasps)} candidates from {cs.num_samples} samples"
    )
    stages = ", ".join(f"{k} {v * 1000:.0f} ms" for k, v in s.items() if v is not None)
    print(f"time: {stages}")


def _cloud_from_args(path: str, viewpoints: list[list[float]] | None) -> ViewCloud:
    vps = np.array(viewpoints) if viewpoints else None
    return ViewCloud.create(read_points(path), viewpoints=vps, frame_id=Path(path).stem)


def _synthetic_scene() -> ViewCloud:
    """A box and a can on a table seen by two cameras 53 degrees apart."""
    import open3d as o3d

    from services.detection.raycast import look_at_viewpoints, multi_view_cloud

    table = o3d.geometry.TriangleMesh.create_box(0.6, 0.6, 0.02)
    table.translate([-0.3, -0.3, -0.02])
    box = o3d.geometry.TriangleMesh.create_box(0.05, 0.07, 0.12)
    box.translate([-0.08, -0.035, 0.0])
    can = o3d.geometry.TriangleMesh.create_cylinder(0.03, 0.11, resolution=64)
    can.translate([0.06, 0.02, 0.055])
    target = np.array([0.0, 0.0, 0.05])
    vps = look_at_viewpoints(target, 0.7, [-26.5, 26.5], 35.0)
    return multi_view_cloud([table, box, can], vps, target, width=480, height=360)


def cmd_demo(args: argparse.Namespace) -> int:
    scan = Path(args.cloud) if args.cloud else DEMO_SCAN
    if scan.is_file():
        cloud, label = _cloud_from_args(str(scan), None), str(scan)
    else:
        print(f"{scan} not found: using a synthetic scene (box and can on a table)")
        cloud, label = _synthetic_scene(), "synthetic scene"
    run = run_detection(cloud, CandidateParams(num_samples=args.num_samples, seed=args.seed))
    _summary(run, label)
    print(
        f"{len(run.images)} grasp images of {run.images.shape[1]} x {run.images.shape[2]} x "
        f"{run.images.shape[3]}. No classifier is trained yet, so candidates are unscored;"
    )
    print("listed: those with the most points between the fingers.")
    _print_table(run, args.top)
    return 0


def cmd_candidates(args: argparse.Namespace) -> int:
    cloud = _cloud_from_args(args.scan, args.viewpoint)
    params = CandidateParams(num_samples=args.num_samples, seed=args.seed, workers=args.workers)
    run = run_detection(cloud, params, ImageParams(representation=args.channels))
    if args.json:
        doc = {"frame_id": cloud.frame_id, "seconds": run.seconds, "grasps": candidates_json(run)}
        write_atomic(args.json, json.dumps(doc, indent=1))
        print(f"wrote {len(run.candidates.grasps)} candidates to {args.json}")
    else:
        _summary(run, args.scan)
        _print_table(run, args.top)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="graspd", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = p.add_subparsers(dest="command", required=True)

    demo = sub.add_parser("demo", help="run detection on the demo scan and print candidates")
    demo.add_argument("--cloud", help=f"point-cloud file (default: {DEMO_SCAN})")
    demo.add_argument("--num-samples", type=int, default=500)
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--top", type=int, default=10)
    demo.set_defaults(fn=cmd_demo)

    cand = sub.add_parser("candidates", help="grasp candidates of a point-cloud file")
    cand.add_argument("scan", help="PCD or PLY file")
    cand.add_argument(
        "--viewpoint",
        type=float,
        nargs=3,
        action="append",
        metavar=("X", "Y", "Z"),
        help="camera position in the cloud's frame (repeat; default: origin)",
    )
    cand.add_argument("--num-samples", type=int, default=500)
    cand.add_argument("--seed", type=int, default=0)
    cand.add_argument("--workers", type=int, default=0)
    cand.add_argument("--channels", choices=REPRESENTATIONS, default="15")
    cand.add_argument("--top", type=int, default=10)
    cand.add_argument("--json", metavar="OUT.json", help="write every candidate as JSON")
    cand.set_defaults(fn=cmd_candidates)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.fn(args)
    except InvalidArgumentError as exc:
        print(f"graspd: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    sys.exit(main())
