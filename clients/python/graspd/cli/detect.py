"""``graspd detect SCAN``: scored grasps of a point-cloud file or of one camera's depth image,
through a detection service (``--server``) or, with the detection extra installed, in this
process. Both paths build the same DetectGraspsRequest, so they give the same grasps.

SCAN is a cloud (PCD, PLY, XYZ; an NPY of shape (N, 3), or (H, W, 3) for an organized cloud)
or a depth image (a PNG, or an NPY of shape (H, W)) with ``--intrinsics``. Every option of
the request is a flag, from the one table in graspd.schema.request_options."""

from __future__ import annotations

import argparse
import struct
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from graspd.cli.arguments import (
    add_backend_arguments,
    add_depth_arguments,
    add_viewpoint_argument,
    print_grasp_table,
    read_matrix,
)
from graspd.cli.output import add_json_argument, emit_json, note
from graspd.cli.plugins import install_hint
from graspd.schema.errors import InvalidArgumentError

LOCAL_DETECT = "local_detect"  # the hook the detection extra provides
SCAN = "scan"


def register(sub: argparse._SubParsersAction, hooks: dict) -> None:
    from graspd.schema.request_options import add_request_arguments

    det = sub.add_parser(
        "detect",
        help="scored grasps of a point-cloud file or a depth image",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    det.add_argument(
        SCAN,
        help="a point-cloud file (PCD, PLY, XYZ, NPY (N, 3) or (H, W, 3)) or a depth image "
        "(PNG, float or 16-bit TIFF, NPY (H, W); with --intrinsics)",
    )
    add_scan_source_arguments(det, "seconds (with --server)")
    det.add_argument("--top", type=int, default=10, help="grasps printed and drawn")
    add_json_argument(det, "the grasps, best first")
    det.add_argument("--png", metavar="OUT.png", help="draw the cloud and the best grasps")
    add_request_arguments(det)
    det.set_defaults(fn=lambda args: cmd_detect(args, hooks))


def add_scan_source_arguments(p: argparse.ArgumentParser, timeout_help: str) -> None:
    """What build_scan_request and run_detection read besides SCAN and the request's options:
    the viewpoint, a depth image's camera, the detection server and the in-process backend
    (graspd detect and graspd view take the same)."""
    add_viewpoint_argument(p)
    add_depth_arguments(p)
    p.add_argument("--server", help="detection service: host:port (gRPC) or http://host:port")
    p.add_argument("--timeout", type=float, default=60.0, help=timeout_help)
    add_backend_arguments(p, "in-process only; a server has its own")


@dataclass
class ScanInput:
    """What SCAN held: the request's points (for counting and drawing) and how to say it."""

    kind: str  # "cloud", "organized cloud" or "depth image"
    points: np.ndarray | None  # (N, 3) in the request's frame, NaN rows kept; None: a depth image
    viewpoints: np.ndarray | None
    num_points: int  # points (or pixels) the request carries
    image_size: tuple[int, int] | None = None
    camera_pose: np.ndarray | None = None  # a depth image's T_frame_camera
    colors: np.ndarray | None = None  # a cloud file's per-point colours, rows as in points

    def describe(self) -> str:
        if self.kind == "depth image":
            h, w = self.image_size or (0, 0)
            return f"{w} x {h} depth image"
        valid = int(np.isfinite(self.points).all(axis=1).sum())
        if self.kind == "organized cloud":
            h, w = self.image_size or (0, 0)
            return f"{valid} points ({w} x {h} organized)"
        return f"{valid} points"


def _png_size(data: bytes, label: str) -> tuple[int, int]:
    """(height, width) from a PNG's IHDR chunk or a TIFF's first image directory."""
    from graspd.schema.wire import TIFF_SIGNATURES

    if data.startswith(TIFF_SIGNATURES):
        return _tiff_size(data, label)
    if len(data) < 24 or data[12:16] != b"IHDR":
        raise InvalidArgumentError(label, "is not a PNG file")
    width, height = struct.unpack(">II", data[16:24])
    return height, width


def _tiff_size(data: bytes, label: str) -> tuple[int, int]:
    """(height, width) from a TIFF's first IFD: tags 256 (ImageWidth) and 257 (ImageLength)."""
    order = "<" if data[:2] == b"II" else ">"
    try:
        (ifd,) = struct.unpack(order + "I", data[4:8])
        (count,) = struct.unpack(order + "H", data[ifd : ifd + 2])
        size = {}
        for k in range(count):
            entry = data[ifd + 2 + 12 * k : ifd + 14 + 12 * k]
            tag, kind = struct.unpack(order + "HH", entry[:4])
            if tag in (256, 257):
                fmt = order + ("H" if kind == 3 else "I")
                size[tag] = struct.unpack(fmt, entry[8 : 8 + struct.calcsize(fmt)])[0]
        return size[257], size[256]
    except (struct.error, KeyError):
        raise InvalidArgumentError(label, "is a TIFF file with no readable image size") from None


def _decode_png(data: bytes, label: str) -> np.ndarray:
    """A depth PNG's or TIFF's array, for drawing only (the server decodes them; this needs
    Pillow)."""
    try:
        import io

        from PIL import Image
    except ImportError:
        raise InvalidArgumentError(
            label, "drawing a PNG depth image here needs Pillow (pip install pillow)"
        ) from None
    return np.asarray(Image.open(io.BytesIO(data)))


def depth_points(
    depth: np.ndarray,
    intrinsics: tuple[float, float, float, float],
    depth_scale: float | None,
    camera_pose: np.ndarray | None,
) -> np.ndarray:
    """(H*W, 3) points of a depth image (NaN rows where it has no depth), in the pose's frame:
    the pinhole model the server uses (graspd.schema.pinhole)."""
    from graspd.schema.pinhole import DEFAULT_INTEGER_SCALE, camera_points

    d = np.asarray(depth)
    if depth_scale is None:
        depth_scale = 1.0 if d.dtype.kind == "f" else DEFAULT_INTEGER_SCALE
    z = d.astype(np.float64) * depth_scale
    z[~np.isfinite(z) | (z <= 0)] = np.nan
    pts = camera_points(z, *intrinsics)
    if camera_pose is not None:
        pts = pts @ camera_pose[:3, :3].T + camera_pose[:3, 3]
    return pts


def _read_color(path: str) -> np.ndarray | bytes:
    p = Path(path)
    if not p.is_file():
        raise InvalidArgumentError("--color", f"no such file: {p}")
    data = p.read_bytes()
    if p.suffix.lower() == ".npy":
        from graspd.schema.cloud_files import load_npy

        return load_npy(data, "--color")
    return data


def _refuse_depth_flags(args: argparse.Namespace, kind: str) -> None:
    for flag, value in (
        ("--intrinsics", args.intrinsics),
        ("--depth-scale", args.depth_scale),
        ("--camera-pose", args.camera_pose),
        ("--color", args.color),
    ):
        if value is not None:
            raise InvalidArgumentError(
                flag, f"applies to a depth image, and {args.scan} is a {kind}"
            )


def build_scan_request(args: argparse.Namespace):
    """The DetectGraspsRequest for SCAN and the flags, and what SCAN held."""
    from graspd.client import DepthCamera, build_detect_request
    from graspd.schema.cloud_files import detect_format, is_depth_array, load_npy, read_cloud
    from graspd.schema.request_options import apply_arguments
    from graspd.schema.wire import PNG_SIGNATURE, TIFF_SIGNATURES, pose_from_matrix

    path = Path(args.scan)
    if not path.is_file():
        raise InvalidArgumentError(SCAN, f"no such file: {path}")
    data = path.read_bytes()
    depth: np.ndarray | bytes | None = None
    if data.startswith(PNG_SIGNATURE) or data.startswith(TIFF_SIGNATURES):
        depth = data
    elif path.suffix.lower() == ".npy":
        array = load_npy(data, SCAN)
        if is_depth_array(array):
            depth = array
    frame_id = path.stem
    if depth is None:
        cloud = read_cloud(data, detect_format(data, path.name), field=SCAN)
        kind = "organized cloud" if cloud.organized else "cloud"
        _refuse_depth_flags(args, kind)
        if args.mask is not None and not cloud.organized:
            raise InvalidArgumentError(
                "--mask",
                f"{args.scan} is not an organized cloud (its PCD HEIGHT is 1): a mask applies "
                "to a depth image or an organized cloud",
            )
        viewpoints = np.array(args.viewpoint) if args.viewpoint else None
        req = build_detect_request(cloud.request_points(), viewpoints, frame_id=frame_id)
        scan = ScanInput(
            kind, cloud.points, viewpoints, len(cloud.points), cloud.image_size, colors=cloud.colors
        )
    else:
        if args.intrinsics is None:
            raise InvalidArgumentError(
                "--intrinsics",
                f"{args.scan} is a depth image: give its camera's --intrinsics FX FY CX CY",
            )
        if args.viewpoint:
            raise InvalidArgumentError(
                "--viewpoint", "a depth image's camera is its --camera-pose, not a viewpoint"
            )
        pose = None
        if args.camera_pose is not None:
            pose = read_matrix(args.camera_pose, "--camera-pose")
            pose_from_matrix(pose, "--camera-pose")  # refuse a non-rigid one, naming the flag
        if args.depth_scale is not None and not args.depth_scale > 0:
            raise InvalidArgumentError("--depth-scale", f"must be > 0, got {args.depth_scale}")
        color = _read_color(args.color) if args.color is not None else None
        camera = DepthCamera(depth, tuple(args.intrinsics), args.depth_scale, pose, color)
        req = build_detect_request(None, frame_id=frame_id, depth_images=[camera])
        size = _png_size(depth, SCAN) if isinstance(depth, bytes) else depth.shape
        viewpoints = None if pose is None else pose[:3, 3][None, :]
        scan = ScanInput("depth image", None, viewpoints, size[0] * size[1], size, pose)
    apply_arguments(req, args)
    return req, scan


def detect_scan(args: argparse.Namespace, hooks: dict):
    """(ScanInput, GraspSet, DetectGraspsResponse) of SCAN, from the server or in this
    process."""
    req, scan = build_scan_request(args)
    return scan, *run_detection(req, scan, args, hooks)


def run_detection(req, scan: ScanInput, args: argparse.Namespace, hooks: dict):
    """(GraspSet, DetectGraspsResponse) of a built request, from --server or in this process."""
    from graspd.client import DetectionClient
    from graspd.grasps import GraspSet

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
        resp = local(req, args, scan.num_points)
    return GraspSet.from_response(resp), resp


def tabletop_json(resp) -> dict | None:
    """The response's support plane and clusters as JSON (None when it has none)."""
    if not resp.HasField("tabletop"):
        return None
    t = resp.tabletop
    n = t.plane.normal

    def vec(v) -> list[float]:
        return [v.x, v.y, v.z]

    return {
        "plane": {
            "normal": [n.x, n.y, n.z],
            "offset_m": t.plane.offset_m,
            "inlier_fraction": t.plane.inlier_fraction,
        },
        "clusters": [
            {
                "point_count": c.point_count,
                "centroid": vec(c.centroid),
                "bounds": {"min": vec(c.bounds.min_corner_m), "max": vec(c.bounds.max_corner_m)},
            }
            for c in t.clusters
        ],
    }


def scan_points(args: argparse.Namespace, scan: ScanInput, label: str) -> np.ndarray:
    """SCAN's points in the request's frame (NaN rows kept): a depth image is back-projected
    here, as the server does, only to be drawn."""
    if scan.points is not None:
        return scan.points
    data = Path(args.scan).read_bytes()
    if not data.startswith(b"\x93NUMPY"):  # a PNG or TIFF
        depth = _decode_png(data, label)
    else:
        from graspd.schema.cloud_files import load_npy

        depth = load_npy(data, SCAN)
    return depth_points(depth, tuple(args.intrinsics), args.depth_scale, scan.camera_pose)


def cmd_detect(args: argparse.Namespace, hooks: dict) -> int:
    from graspd.rpc import GraspdError

    try:
        scan, grasps, resp = detect_scan(args, hooks)
    except (GraspdError, InvalidArgumentError) as exc:
        print(f"graspd: error: {exc}", file=sys.stderr)
        return 2
    stats = resp.stats
    where = args.server or "in-process"
    line = (
        f"{args.scan}: {scan.describe()}, {stats.region_points} region points, "
        f"{stats.candidate_count} candidates, {len(grasps)} grasps "
        f"({where}, {stats.total_seconds:.2f} s, {stats.model})"
    )
    tabletop = tabletop_json(resp)
    if args.json:
        note(line)
        emit_json(
            args.json,
            {
                "scan": str(args.scan),
                "input": scan.kind,
                "frame_id": grasps.frame_id,
                "candidate_count": stats.candidate_count,
                "points_used": stats.points_used,
                "region_points": stats.region_points,
                "tabletop": tabletop,
                "seconds": dict(stats.stage_seconds, total=stats.total_seconds),
                "model": stats.model,
                "grasps": grasps.to_dicts(),
            },
        )
    else:
        print(line)
        if tabletop is not None:
            p = tabletop["plane"]
            normal = " ".join(f"{v:+.3f}" for v in p["normal"])
            print(
                f"support plane: normal {normal}, offset {p['offset_m']:+.3f} m, "
                f"{p['inlier_fraction']:.0%} of the points; {len(tabletop['clusters'])} clusters"
            )
        print_grasp_table(
            grasps.positions, grasps.approaches, grasps.widths_m, grasps.scores, args.top
        )
    if args.png:
        from graspd.render import render_grasps_png

        try:
            points = scan_points(args, scan, "--png")
        except InvalidArgumentError as exc:
            print(f"graspd: error: {exc}", file=sys.stderr)
            return 2
        points = points[np.isfinite(points).all(axis=1)]
        eye = scan.viewpoints[0] if scan.viewpoints is not None else None
        render_grasps_png(args.png, points, grasps, eye=eye, top=args.top)
        (note if args.json else print)(f"wrote {args.png}")
    return 0
