"""``graspd view SCAN`` and ``graspd view RUN_DIR``: the grasps in 3D, in a browser.

SCAN is whatever ``graspd detect`` reads (with the same options); its grasps come from the
detection service (``--server``) or, with the detection extra installed, from this process.
With ``--planner`` each grasp also shows its plan or why the planner pruned it. RUN_DIR is a
clutter run recorded with ``graspd bench clutter --record-scenes``: one scene per attempt.

The page is served on 127.0.0.1 (``--port``, 0: any free port) until Ctrl-C; ``--html OUT``
writes one self-contained file instead, which opens in a browser with no server."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

from graspd.cli.arguments import (
    read_matrix,
)
from graspd.cli.output import note
from graspd.schema.errors import InvalidArgumentError

TARGET = "target"


def register(sub: argparse._SubParsersAction, hooks: dict) -> None:
    from graspd.cli.detect import add_scan_source_arguments
    from graspd.schema.request_options import add_request_arguments

    v = sub.add_parser(
        "view",
        help="a scan's grasps, or a recorded clutter run, in 3D in a browser",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    v.add_argument(
        TARGET,
        metavar="SCAN|RUN_DIR",
        help="a point-cloud file or depth image (as graspd detect reads), or a clutter run's "
        "folder recorded with --record-scenes",
    )
    v.add_argument(
        "--planner",
        help="planner service (host:port): plan the grasps and show each one's plan or the "
        "reason it was pruned",
    )
    v.add_argument(
        "--base-from-scan",
        metavar="MATRIX",
        help="with --planner: the scan's pose in the robot's base frame, a 4 x 4 T_base_scan "
        "(text or NPY; default: the scan is in the base frame)",
    )
    v.add_argument(
        "--robot",
        default="",
        help="with --planner: the arm to plan for (baxter, the default; panda, ur5, or one the "
        "planner was started with); another arm needs its --joints",
    )
    v.add_argument(
        "--joints",
        type=float,
        nargs="+",
        metavar="RAD",
        help="with --planner: the arm's joints, from which the utility measures each plan's "
        "joint-space distance (default: Baxter's right arm at zero, s0 to w2)",
    )
    v.add_argument("--host", default="127.0.0.1", help="listen here (beyond loopback: --token)")
    v.add_argument("--port", type=int, default=8090, help="listen on this port (0: any free one)")
    v.add_argument(
        "--token",
        default=os.environ.get("GRASPD_VIEWER_TOKEN"),
        help="a secret every request must carry (env GRASPD_VIEWER_TOKEN); needed beyond loopback",
    )
    v.add_argument("--html", metavar="OUT.html", help="write one self-contained page and exit")
    v.add_argument(
        "--round",
        type=int,
        action="append",
        metavar="N",
        help="RUN_DIR: only this round's attempts (repeatable; an exported page holds every "
        "scene it shows, about 1.7 MB per passive attempt)",
    )
    add_scan_source_arguments(v, "seconds per service call")
    add_request_arguments(v)
    v.set_defaults(fn=lambda args: cmd_view(args, hooks))


def _transform_grasps(grasps, t: np.ndarray):
    """The grasps' messages in the frame T maps them into."""
    from graspd.schema.transforms import quaternions_from_rotations
    from graspd.schema.wire import grasp_messages

    r, p = t[:3, :3], t[:3, 3]
    rotations = np.einsum("ij,njk->nik", r, grasps.rotations)
    return grasp_messages(
        grasps.positions @ r.T + p,
        quaternions_from_rotations(rotations),
        grasps.widths_m,
        grasps.scores,
        grasps.sample_points @ r.T + p,
    )


def plan_scene(scene, points: np.ndarray, args: argparse.Namespace):
    """Ask the planner about every grasp of the scene (in the base frame --base-from-scan
    gives): each grasp's plan or the reason it was pruned."""
    from graspd.client import PlannerClient
    from graspd.schema.wire import encode_point_cloud, pose_from_matrix
    from graspd.v1 import joints_pb2, planning_pb2

    if args.joints is None and args.robot not in ("", "baxter"):
        raise InvalidArgumentError("--joints", f"give the {args.robot}'s joint positions")
    joints = [0.0] * 7 if args.joints is None else args.joints
    t = np.eye(4)
    if args.base_from_scan:
        t = read_matrix(args.base_from_scan, "--base-from-scan")
        pose_from_matrix(t, "--base-from-scan")  # refuse a non-rigid one, naming the flag
    request = planning_pb2.PlanGraspsRequest(
        grasps=_transform_grasps(scene.grasps, t),
        cloud=encode_point_cloud(points @ t[:3, :3].T + t[:3, 3]),
        joint_state=joints_pb2.JointState(positions_rad=joints),
        robot=args.robot,
    )
    if args.min_aperture_m is not None:
        request.params.min_width_m = args.min_aperture_m
    if args.max_aperture_m is not None:
        request.params.max_width_m = args.max_aperture_m
    request.params.max_plans = max(1, len(scene.grasps))
    with PlannerClient(args.planner) as client:
        response = client.plan(request, timeout_s=args.timeout)
    return scene.with_plans(response)


def scan_scene(args: argparse.Namespace, hooks: dict):
    """The scene of SCAN: its points, the detector's grasps and, with --planner, their plans."""
    from graspd.cli.detect import build_scan_request, run_detection, scan_points
    from graspd.viewer.scene import Scene

    args.scan = args.target
    req, scan = build_scan_request(args)
    points = scan_points(args, scan, TARGET)
    finite = np.isfinite(points).all(axis=1)
    if not finite.any():
        raise InvalidArgumentError(TARGET, f"{args.target} holds no points (none is finite)")
    grasps, resp = run_detection(req, scan, args, hooks)
    stats = resp.stats
    scene = Scene(
        points=points,
        grasps=grasps,
        colors=scan.colors,
        viewpoints=scan.viewpoints if scan.viewpoints is not None else np.zeros((0, 3)),
        title=Path(args.target).name,
        info={
            "scan": str(args.target),
            "input": scan.kind,
            "candidates": stats.candidate_count,
            "model": stats.model,
            "seconds": round(stats.total_seconds, 3),
        },
    ).with_hand(req.hand if req.HasField("hand") else None)
    note(
        f"{args.target}: {scan.describe()}, {stats.candidate_count} candidates, "
        f"{len(grasps)} grasps ({args.server or 'in-process'}, {stats.total_seconds:.2f} s)"
    )
    if args.planner:
        scene = plan_scene(scene, points[finite], args)
        planned = sum(r == "planned" for r in scene.reasons)
        note(f"planner {args.planner}: {planned} of {len(grasps)} grasps planned")
    return scene


def _scenes(args: argparse.Namespace, hooks: dict) -> tuple[str, list]:
    target = Path(args.target)
    if not target.exists():
        raise InvalidArgumentError(TARGET, f"no such file or folder: {target}")
    if target.is_dir():
        from graspd.viewer.runs import recorded_scenes

        scenes = recorded_scenes(target, set(args.round) if args.round else None)
        note(f"{target}: {len(scenes)} recorded attempts")
        return f"clutter run {target.resolve().name}", scenes
    if args.round:
        raise InvalidArgumentError("--round", f"applies to a run's folder, and {target} is a file")
    return target.name, [(target.name, scan_scene(args, hooks))]


def cmd_view(args: argparse.Namespace, hooks: dict) -> int:
    from graspd.rpc import GraspdError
    from graspd.schema.files import write_atomic
    from graspd.viewer.page import page_html
    from graspd.viewer.server import ViewerServer

    server = None
    try:
        if args.html is None:  # the port first: a busy one is refused before any detection
            server = ViewerServer(args.host, args.port, args.token)
        title, scenes = _scenes(args, hooks)
        if server is None:
            loaded = [(label, s() if callable(s) else s) for label, s in scenes]
            write_atomic(args.html, page_html(title, loaded))
            print(f"wrote {args.html} ({Path(args.html).stat().st_size / 1e6:.1f} MB)")
            return 0
    except (GraspdError, InvalidArgumentError) as exc:
        if server is not None:
            server.close()
        print(f"graspd: error: {exc}", file=sys.stderr)
        return 2
    server.title = title
    for label, scene in scenes:
        server.add(label, scene)
    print(f"graspd viewer: {server.url} (Ctrl-C stops it)", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.close()
    return 0
