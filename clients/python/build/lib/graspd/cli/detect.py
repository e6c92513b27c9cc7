"""``graspd detect SCAN``: scored grasps of a point-cloud file, through a detection service
(``--server``) or, with the detection extra installed, in this process. Both paths build the
same DetectGraspsRequest, so they give the same grasps."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from graspd.cli.arguments import (
    MIRROR_AVERAGE_HELP,
    add_backend_arguments,
    add_scan_arguments,
    print_grasp_table,
)
from graspd.cli.output import add_json_argument, emit_json, note
from graspd.cli.plugins import install_hint

LOCAL_DETECT = "local_detect"  # the hook the detection extra provides


def register(sub: argparse._SubParsersAction, hooks: dict) -> None:
    det = sub.add_parser("detect", help="scored grasps of a point-cloud file")
    add_scan_arguments(det)
    det.add_argument("--server", help="detection service: host:port (gRPC) or http://host:port")
    det.add_argument("--timeout", type=float, default=60.0, help="seconds (with --server)")
    det.add_argument("--num-samples", type=int, default=500)
    det.add_argument("--seed", type=int, default=0)
    det.add_argument("--channels", choices=("15", "3"), default="15")
    det.add_argument("--min-score", type=float, default=None)
    det.add_argument("--max-grasps", type=int, default=0, help="0: all")
    det.add_argument("--cluster", action="store_true", help="GPD's grasp clustering")
    det.add_argument("--mirror-average", action="store_true", help=MIRROR_AVERAGE_HELP)
    add_backend_arguments(det, "in-process only; a server has its own")
    det.add_argument("--top", type=int, default=10, help="grasps printed and drawn")
    add_json_argument(det, "the grasps, best first")
    det.add_argument("--png", metavar="OUT.png", help="draw the cloud and the best grasps")
    det.set_defaults(fn=lambda args: cmd_detect(args, hooks))


def detect_scan(args: argparse.Namespace, hooks: dict):
    """(points, viewpoints, GraspSet, stats) of a scan, from the server or in this process."""
    from graspd.client import DetectionClient, build_detect_request
    from graspd.cloud_files import read_points
    from graspd.grasps import GraspSet

    points = read_points(args.scan)
    viewpoints = np.array(args.viewpoint) if args.viewpoint else None
    req = build_detect_request(
        points,
        viewpoints,
        frame_id=Path(args.scan).stem,
        num_samples=args.num_samples,
        seed=args.seed,
        representation=args.channels,
        min_score=args.min_score,
        max_grasps=args.max_grasps or None,
        cluster=args.cluster,
        mirror_average=args.mirror_average or None,
    )
    if args.server:
        with DetectionClient(args.server) as client:
            resp = client.detect_request(req, timeout_s=args.timeout)
    else:
        local = hooks.get(LOCAL_DETECT)
        if local is None:
            raise SystemExit(
                "graspd: error: no --server given, and detecting in this process needs the "
                f"detection service's code: pass --server HOST:PORT, or {install_hint('detection')}"
            )
        resp = local(req, args, len(points))
    return points, viewpoints, GraspSet.from_response(resp), resp.stats


def cmd_detect(args: argparse.Namespace, hooks: dict) -> int:
    from graspd.rpc import GraspdError
    from graspd.schema.errors import InvalidArgumentError

    try:
        points, viewpoints, grasps, stats = detect_scan(args, hooks)
    except (GraspdError, InvalidArgumentError) as exc:
        print(f"graspd: error: {exc}", file=sys.stderr)
        return 2
    where = args.server or "in-process"
    line = (
        f"{args.scan}: {len(points)} points, {stats.candidate_count} candidates, "
        f"{len(grasps)} grasps ({where}, {stats.total_seconds:.2f} s, {stats.model})"
    )
    if args.json:
        note(line)
        emit_json(
            args.json,
            {
                "scan": str(args.scan),
                "frame_id": grasps.frame_id,
                "candidate_count": stats.candidate_count,
                "seconds": dict(stats.stage_seconds, total=stats.total_seconds),
                "model": stats.model,
                "grasps": grasps.to_dicts(),
            },
        )
    else:
        print(line)
        print_grasp_table(
            grasps.positions, grasps.approaches, grasps.widths_m, grasps.scores, args.top
        )
    if args.png:
        from graspd.render import render_grasps_png

        eye = viewpoints[0] if viewpoints is not None else None
        render_grasps_png(args.png, points, grasps, eye=eye, top=args.top)
        (note if args.json else print)(f"wrote {args.png}")
    return 0
