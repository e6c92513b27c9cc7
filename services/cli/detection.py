"""The detection extra's commands: ``graspd candidates``, ``graspd demo-scan`` and in-process
``graspd detect`` (the SDK's detect without --server). Heavy imports wait for the command to run,
so that registering these commands costs the SDK's other commands nothing."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from graspd.cli.arguments import add_scan_arguments, print_grasp_table
from graspd.cli.output import add_json_argument, emit_json
from services.cli.extras import require

EXTRA = "detection"
MODULES = ("numpy", "open3d", "torch")
DEMO_SCAN = Path(__file__).resolve().parents[2] / "examples" / "scans" / "table_mug.pcd"


def register(sub: argparse._SubParsersAction, hooks: dict) -> None:
    hooks["local_detect"] = local_detect
    scan_demo = sub.add_parser("demo-scan", help="detection on the demo scan, no services")
    scan_demo.add_argument("--cloud", help=f"point-cloud file (default: {DEMO_SCAN})")
    scan_demo.add_argument("--num-samples", type=int, default=500)
    scan_demo.add_argument("--seed", type=int, default=0)
    scan_demo.add_argument("--top", type=int, default=10)
    scan_demo.set_defaults(fn=cmd_demo_scan)

    cand = sub.add_parser("candidates", help="grasp candidates of a point-cloud file")
    add_scan_arguments(cand)
    cand.add_argument("--num-samples", type=int, default=500)
    cand.add_argument("--seed", type=int, default=0)
    cand.add_argument("--workers", type=int, default=0)
    cand.add_argument("--channels", choices=("15", "12", "3", "kappler"), default="15")
    cand.add_argument("--top", type=int, default=10)
    add_json_argument(cand, "every candidate")
    cand.set_defaults(fn=cmd_candidates)


def local_detect(req, args: argparse.Namespace, num_points: int):
    """The DetectGraspsResponse of the in-process detector for the SDK's request."""
    require("detect", EXTRA, MODULES)
    from services.detection.detector import Detector, DetectorConfig
    from services.detection.wire import decode_request, encode_result

    representation = getattr(args, "representation", None) or "15"
    detector = Detector(
        DetectorConfig(representations=(representation,), backend=args.backend, device=args.device)
    )
    detector.load()
    return encode_result(detector.detect(decode_request(req, max_points=num_points)))


def candidates_json(run) -> list[dict]:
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


def _print_table(run, top: int) -> None:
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


def _summary(run, label: str) -> None:
    cs = run.candidates
    s = run.seconds
    print(
        f"{label}: {len(cs.prepared.voxel_of_input)} points, {len(cs.prepared.points)} after "
        f"3 mm voxels; {len(cs.grasps)} candidates from {cs.num_samples} samples"
    )
    stages = ", ".join(f"{k} {v * 1000:.0f} ms" for k, v in s.items() if v is not None)
    print(f"time: {stages}")


def _cloud_from_args(path: str, viewpoints: list[list[float]] | None):
    from services.detection.cloud import ViewCloud
    from services.detection.cloud_files import read_points

    vps = np.array(viewpoints) if viewpoints else None
    return ViewCloud.create(read_points(path), viewpoints=vps, frame_id=Path(path).stem)


def _synthetic_scene():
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


def _default_classifier():
    from services.detection.classifier import DEFAULT_WEIGHTS, GraspClassifier

    path = DEFAULT_WEIGHTS["15"]
    return GraspClassifier.load(path) if path.is_file() else None


def cmd_demo_scan(args: argparse.Namespace) -> int:
    require("demo-scan", EXTRA, MODULES)
    from services.detection.params import CandidateParams
    from services.detection.pipeline import run_detection

    scan = Path(args.cloud) if args.cloud else DEMO_SCAN
    if scan.is_file():
        cloud, label = _cloud_from_args(str(scan), None), str(scan)
    else:
        print(f"{scan} not found: using a synthetic scene (box and can on a table)")
        cloud, label = _synthetic_scene(), "synthetic scene"
    classifier = _default_classifier()
    params = CandidateParams(num_samples=args.num_samples, seed=args.seed)
    run = run_detection(cloud, params, classifier=classifier)
    _summary(run, label)
    if classifier is None:
        print("No trained weights found: candidates are unscored; listed: those with the most")
        print("points between the fingers.")
        _print_table(run, args.top)
    else:
        g = run.candidates.grasps
        print(
            f"scored by LeNet ({classifier.representation} channels): "
            f"{int((g.scores >= 0.5).sum())} of {len(g)} candidates above 0.5; best first:"
        )
        print_grasp_table(g.positions, g.approaches, g.widths, g.scores, args.top)
    return 0


def cmd_candidates(args: argparse.Namespace) -> int:
    require("candidates", EXTRA, MODULES)
    from services.detection.params import CandidateParams, ImageParams
    from services.detection.pipeline import run_detection

    cloud = _cloud_from_args(args.scan, args.viewpoint)
    params = CandidateParams(num_samples=args.num_samples, seed=args.seed, workers=args.workers)
    run = run_detection(cloud, params, ImageParams(representation=args.channels))
    if args.json:
        doc = {"frame_id": cloud.frame_id, "seconds": run.seconds, "grasps": candidates_json(run)}
        emit_json(args.json, doc)
    else:
        _summary(run, args.scan)
        _print_table(run, args.top)
    return 0
